"""An extended Kalman filter of the LV-FV relative correction, on filterpy.

Two state models, chosen by :attr:`EkfConfig.model`:

``"offset"``
    The state is the correction ``c = e_LV - e_FV`` itself (north, east), a
    random walk whose one-sigma grows by ``offset_rate_percent_dt`` percent of
    the DR distance both vehicles travel between updates: the classic "DR
    error is a percentage of distance travelled" specification.
``"drift"``
    The state is ``x = (o_n, o_e, a_L, b_L, a_F, b_F)`` of
    :func:`~coopnav.models.drift.offset_drift_matrix`: the correction at the DR
    origins (the unknown initial offset, prior ``DriftPrior.offset_sigma_m``)
    and each vehicle's compass bias and speed scale error, so
    ``c(t) = o + M(t) theta`` with ``M`` built from the DR displacements. A
    random walk of ``theta`` acts on the displacement still to come (``o``
    takes the opposite step), as a slowly varying bias does.

One concept per module:

* :mod:`.config`: :class:`EkfConfig` and the prior covariance;
* :mod:`.model`: the correction map ``G(t)``, the process noise, the range
  function with its Jacobian, and the gauge floor of the reported covariance
  (no more known along the common turn of both tracks than the prior says;
  pure functions of the inputs);
* :mod:`.window`: the global start and the re-checks, the window's MAP fit a
  (re)start begins from (:mod:`coopnav.estimators.hypotheses` finds the placements);
* :mod:`.consistency`: the NIS monitor behind the ``"inconsistent"`` status;
* :mod:`.adaptive`: the range sigma the checks' windows show, when the stated one is too small;
* :mod:`.restarts`: the filter's global start, re-checks and restarts (the base of :class:`EkfEstimator`);
* :mod:`.report`: the reported estimate, from the filter's state: propagated, floored, widened, its status;
* :mod:`.filter`: :class:`EkfEstimator`, the stream and the gated update.
"""

from __future__ import annotations

from coopnav.estimators.ekf.config import EkfConfig, HxFunction
from coopnav.estimators.ekf.consistency import NIS_WINDOW
from coopnav.estimators.ekf.filter import EkfEstimator

__all__ = ["NIS_WINDOW", "EkfConfig", "EkfEstimator", "HxFunction"]
