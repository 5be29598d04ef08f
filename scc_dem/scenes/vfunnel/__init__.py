"""The V-funnel test (EN 12350-9): keys (``keys.py``), the funnel (``geometry.py``), the
gate and the discharge watch (``schedule.py``), the run and its measurements
(``scene.py``)."""
from ..base import Scene
from .keys import KEYS, VFunnelTest, check, check_case, resolve

SCENE = Scene(kind="vfunnel", keys=KEYS, spec=VFunnelTest, check=check, resolve=resolve,
              case_check=check_case, entry="scc_dem.scenes.vfunnel.scene")
