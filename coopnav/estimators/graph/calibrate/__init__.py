"""Self-calibrating noise models: variance component estimation (Helmert / Förstner) on the solved graph.

Groups of rows share one unknown variance factor ``f_g`` (their sigmas are
``sqrt(f_g)`` times the configured ones): per vehicle the odometry rows along
track, across track and of heading, and per link the range rows; each
vehicle's odometry scale is a further unknown. The modules, one concept each:

* :mod:`.redundancy`: the hat matrix's diagonal, each group's redundancy and Förstner factor;
* :mod:`.pooling`: weak groups pooled into one factor, every step bounded;
* :mod:`.scale`: the joint Gauss-Newton step of the odometry scales;
* :mod:`.vce`: the loop, re-noising the solved graph in place (:func:`calibrate`;
  the pair graph runs it at its end, :meth:`~coopnav.estimators.graph.pair.PairGraph.finalize`).
"""

from coopnav.estimators.graph.calibrate.pooling import MIN_REDUNDANCY, Pool, pools
from coopnav.estimators.graph.calibrate.redundancy import (
    Components,
    hat_diagonal,
    kernel_consistency,
    variance_components,
)
from coopnav.estimators.graph.calibrate.scale import scale_steps
from coopnav.estimators.graph.calibrate.vce import Calibration, Estimate, calibrate, with_calibrate

__all__ = [
    "MIN_REDUNDANCY",
    "Calibration",
    "Components",
    "Estimate",
    "Pool",
    "calibrate",
    "hat_diagonal",
    "kernel_consistency",
    "pools",
    "scale_steps",
    "variance_components",
    "with_calibrate",
]
