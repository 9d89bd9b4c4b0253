"""vdsiflc: the VD-SIFLC UUV depth controller as FMI co-simulation FMUs (README, docs/).

    with vdsiflc.DepthLoop() as loop:                         # the three FMUs under cosim
        result = loop.run(vdsiflc.load_scenario("tuning"), {"k": 2.0})
"""

__version__ = "0.1.0"

from vdsiflc.builder import build_all  # noqa: E402 (the submodules read __version__)
from vdsiflc.depth_loop import DepthLoop, default_parameters  # noqa: E402
from vdsiflc.metrics import mission_metrics  # noqa: E402
from vdsiflc.scenario import Scenario, load_scenario  # noqa: E402

__all__ = ["DepthLoop", "Scenario", "__version__", "build_all", "default_parameters", "load_scenario",
           "mission_metrics"]
