"""The virtual rheometer: a direct shear box under a servo-controlled piston at several
confining stresses and shear rates — the assembly's flow curve, its Bingham fit and
whether its strength grows with pressure (frictional) or not (a yield-stress fluid) — or
loaded by its own weight with the paste's pressure on, as a slump's deposit is
(``gravity.py``).
Keys (``keys.py``), the box (``geometry.py``), the piston servo and the shear protocol
(``schedule.py``), the run and the fits (``scene.py``); docs/rheometer.md."""
from ..base import Scene
from .keys import KEYS, RheometerTest, check

SCENE = Scene(kind="rheometer", keys=KEYS, spec=RheometerTest, check=check,
              entry="scc_dem.scenes.rheometer.scene")
