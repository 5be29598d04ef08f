"""The slump-flow test (EN 12350-8): keys (``keys.py``), the cone (``geometry.py``), the
lift and the flow-ceased watch (``schedule.py``), the run and its measurements
(``scene.py``)."""
from ..base import Scene
from .keys import KEYS, SlumpTest, check, check_case

SCENE = Scene(kind="slump", keys=KEYS, spec=SlumpTest, check=check, case_check=check_case,
              entry="scc_dem.scenes.slump.scene")
