"""The peer benchmark scene "settle": keys (``keys.py``) and the run (``scene.py``)."""
from ..base import Scene
from .keys import KEYS, SettleTest, check

SCENE = Scene(kind="settle", keys=KEYS, spec=SettleTest, check=check,
              entry="scc_dem.scenes.settle.scene")
