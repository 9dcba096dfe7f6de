#pragma once
// One binding function per topic; module.cpp calls each on its own submodule.
#include <pybind11/pybind11.h>

namespace skilltransfer::bindings {
void bind_errors(pybind11::module_& m);
void bind_kinematics(pybind11::module_& m);
void bind_fluid(pybind11::module_& m);
void bind_trocar(pybind11::module_& m);
void bind_geometry(pybind11::module_& m);
void bind_metrics(pybind11::module_& m);
void bind_hexa(pybind11::module_& kin);
void bind_recognition(pybind11::module_& m);
}  // namespace skilltransfer::bindings
