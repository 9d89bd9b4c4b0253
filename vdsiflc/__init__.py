"""vdsiflc: the VD-SIFLC UUV depth controller as FMI co-simulation FMUs (README, docs/).

    fmus = vdsiflc.build_all()                                # the three FMUs (only what changed)
    with vdsiflc.DepthLoop() as loop:                         # under cosim
        result = loop.run(vdsiflc.load_scenario("tuning"), {"k": 2.0})
"""

from vdsiflc._version import __version__
from vdsiflc.depth_loop import DepthLoop, default_parameters
from vdsiflc.metrics import mission_metrics
from vdsiflc.product_fmus import build_all
from vdsiflc.scenario import Scenario, load_scenario

__all__ = ["DepthLoop", "Scenario", "__version__", "build_all", "default_parameters", "load_scenario",
           "mission_metrics"]
