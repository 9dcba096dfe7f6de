"""Library plotting leaves the caller's matplotlib alone: no backend switch, no pyplot state.

A user with an interactive backend (or a notebook) who calls a job must keep that backend;
the library draws on its own ``matplotlib.figure.Figure`` objects (``skilltransfer._plotting``).
The dynamic test sets a sentinel backend in a fresh interpreter, runs every plotting entry
point that needs no simulator scene, and checks that the backend is unchanged and that pyplot
was never imported; the static test makes sure no module calls ``matplotlib.use`` or imports
pyplot, which covers the entry points the dynamic test cannot run cheaply.
"""

from __future__ import annotations

import ast
import json
import pathlib
import subprocess
import sys

ROOT = pathlib.Path(__file__).resolve().parents[2]
MPL_NAMES = ("matplotlib", "mpl")

_SCRIPT = r"""
import json, pathlib, sys, types
import matplotlib
matplotlib.use("pdf")  # sentinel: non-interactive, and not the Agg a library might force
import numpy as np

out = pathlib.Path(sys.argv[1])
made = []

from skilltransfer.fluid import instantiate_primitive
from skilltransfer.fluid._cavity import lid_driven_cavity
from skilltransfer.fluid._plot import plot_cavity, plot_instantiation

s = np.linspace(0.0, 1.0, 60)
inst = instantiate_primitive(np.column_stack([0.05 * s, 0.02 * np.sin(np.pi * s)]), 1.0 * s,
                             rate_hz=50.0)
plot_instantiation(inst, out / "fluid.png")
plot_cavity(lid_driven_cavity(100, 12, t_end=0.5), out / "cavity.png")
made += ["fluid.png", "cavity.png"]

from skilltransfer import ArmRecording, Demonstration
from skilltransfer.cli._reproduce import _plot_generic

t = np.linspace(0.0, 1.0, 20)
demo = Demonstration({"hand": ArmRecording(time=t, position=np.column_stack([t, t]) * 0.01,
                                           name="hand")})
_plot_generic([types.SimpleNamespace(position=demo["hand"].position)], [demo],
              out / "reproduce.png", "reproduction")
made.append("reproduce.png")

from skilltransfer.pipelines.lasa_segmentation import run_lasa_segmentation

run_lasa_segmentation(out / "lasa", shapes=["Angle"], progress=False)
made.append("lasa/segments.png")

from skilltransfer.pipelines.knot import run_knot_job

run_knot_job(out / "knot", n_demos=4, non_compliant_fraction=0.0, use_sim=False, progress=False)
made += ["knot/events.png", "knot/segmentation.png", "knot/instantiated.png"]

try:
    from skilltransfer.sim._execute import _clearance_plot
except ImportError:  # the sim extra is optional
    pass
else:
    n = 5
    res = types.SimpleNamespace(
        time=np.linspace(0.0, 1.0, n), zone_names=["organ"], arms=("left", "right"),
        zone_clearance=np.full((n, 2, 1), 0.01), pair_clearance=np.full((n, 2, 2), 0.02),
        report={"zones": {"organ": {"margin_m": 0.002}}})
    (out / "clearance.png").write_bytes(_clearance_plot(res))
    made.append("clearance.png")

print(json.dumps({"backend": matplotlib.get_backend(),
                  "pyplot_imported": "matplotlib.pyplot" in sys.modules, "made": made}))
"""


def test_plotting_functions_keep_the_callers_backend_and_never_use_pyplot(tmp_path):
    run = subprocess.run([sys.executable, "-c", _SCRIPT, str(tmp_path)], capture_output=True,
                         text=True, timeout=300, check=False)
    assert run.returncode == 0, run.stderr[-3000:]
    got = json.loads(run.stdout.strip().splitlines()[-1])
    assert got["backend"] == "pdf"
    assert not got["pyplot_imported"]
    assert len(got["made"]) >= 7
    for name in got["made"]:
        assert (tmp_path / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", name


def _offences(path: pathlib.Path) -> list[str]:
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute):
            f = node.func
            if f.attr == "use" and isinstance(f.value, ast.Name) and f.value.id in MPL_NAMES:
                found.append(f"{path}:{node.lineno}: matplotlib.use(...)")
        elif isinstance(node, ast.Import):
            found += [f"{path}:{node.lineno}: import {a.name}" for a in node.names
                      if a.name == "matplotlib.pyplot"]
        elif isinstance(node, ast.ImportFrom):
            if node.module == "matplotlib.pyplot" or (
                node.module == "matplotlib" and any(a.name == "pyplot" for a in node.names)
            ):
                found.append(f"{path}:{node.lineno}: pyplot import")
    return found


def test_no_library_module_switches_the_backend_or_imports_pyplot():
    files = sorted((ROOT / "python").rglob("*.py")) + sorted((ROOT / "plugins").rglob("*.py"))
    files = [f for f in files if "build" not in f.relative_to(ROOT).parts]
    assert len(files) > 50
    offences = [o for f in files for o in _offences(f)]
    assert offences == []


def test_the_static_check_finds_both_kinds_of_offence(tmp_path):
    bad = tmp_path / "bad.py"
    bad.write_text("import matplotlib\nmatplotlib.use('Agg')\nimport matplotlib.pyplot as plt\n"
                   "from matplotlib import pyplot\n")
    assert len(_offences(bad)) == 3
