#include "bindings.hpp"

namespace py = pybind11;
using namespace skilltransfer::bindings;

PYBIND11_MODULE(_core, m) {
  m.doc() = "skilltransfer C++ core (Eigen, Orocos KDL)";
  bind_errors(m);
  auto kin = m.def_submodule("kinematics", "Serial-chain kinematics built on KDL");
  bind_kinematics(kin);
  bind_hexa(kin);
  auto fluid = m.def_submodule("fluid", "MAC Navier-Stokes solver, arc-length spline, stirring");
  bind_fluid(fluid);
  auto trocar = m.def_submodule("trocar", "Trocar (RCM) kinematics and the PSM-style arm");
  bind_trocar(trocar);
}
