"""Two bonded spheres moving freely for a number of steps (velocities, spins and the bond's own
forces): prints the final positions, velocities and spins at full precision. Run under mpiexec with
1 or 2 ranks (the bond then crosses the boundary between the ranks' sub-domains), or in two halves
through a restart file.

usage: bond_pair_motion.py MODEL STEPS [write RESTART | read RESTART | splitN]

splitN: the first N steps as one run command, the rest as another (what a restart continues from).
"""

import sys
from pathlib import Path

import numpy as np

from cdem.running.engine import Lammps
from cdem.running.plugin_build import plugin_path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
from two_spheres import R, two_sphere_deck  # noqa: E402

MODEL, STEPS = int(sys.argv[1]), int(sys.argv[2])
MODE = sys.argv[3] if len(sys.argv) > 3 else ""
RESTART = sys.argv[4] if len(sys.argv) > 4 else ""

# the cohesive bond (model 4) is given a low strength, so that it softens within the run (bilinear law, G_b 1 J/m^2)
STRENGTH, LAW = ("1e6", 2) if MODEL == 4 else ("5e6", 0)
SETUP = (
    two_sphere_deck(-R, R, f"{MODEL} 30e9 2.4 1.0 {STRENGTH} 10e6 20 1.0 0.1 1.0 0 0 {LAW}", 10, "processors * 1 1")
    + """
velocity all set 0.0 0.0 0.0
set atom 1 vx 0.02 vy -0.01 vz 0.005
set atom 2 vx -0.015 vy 0.02 vz -0.01
set atom 1 omega 3.0 -2.0 1.5
set atom 2 omega -1.0 4.0 -2.5
"""
)
RESUME = f"""
plugin load {plugin_path()}
read_restart {RESTART}
comm_modify vel yes
fix hist all property/atom d2_cdem_hist 30
fix breaks all cdem/bond/breaks 10
"""
RUN = """
timestep 1e-8
fix integrate all nve/bpm/sphere
thermo 100
thermo_style custom step ebond f_breaks[1] f_breaks[8]
"""

with Lammps() as lmp:
    lmp.run_deck((RESUME if MODE == "read" else SETUP) + RUN, "two spheres")
    if MODE.startswith("split"):
        first = int(MODE[5:])
        lmp.command(f"run {first}")
        lmp.command(f"run {STEPS - first}")
    else:
        lmp.command(f"run {STEPS}")
    if MODE == "write":
        lmp.command(f"write_restart {RESTART}")
    state = np.hstack([lmp.gather(name, 3).reshape(-1, 3) for name in ("x", "v", "omega")])
    if lmp.rank == 0:
        print("STATE", " ".join(repr(float(v)) for v in state.ravel()))
