"""What the EKF reports: the correction at a time, its covariance and how far to trust it.

A pure function of the filter's state (:func:`estimate`): the state and covariance
as of the last processed range, propagated to the time asked, the status the
newest check and the NIS monitor give, and the covariance the reader should
trust (the gauge floor, an ambiguous placement's spread, the ring's widening).
"""

from __future__ import annotations

import numpy as np

from coopnav.estimators.ekf import model
from coopnav.estimators.ekf.config import EkfConfig
from coopnav.estimators.ekf.consistency import NisMonitor
from coopnav.estimators.ekf.window import Check
from coopnav.estimators.inputs import RelativeInputs
from coopnav.estimators.ring import RingRadii, ring_widened
from coopnav.frames import FloatArray
from coopnav.messages import EstimateStatus, RelativeEstimate


def _status(config: EkfConfig, check: Check | None, nis: NisMonitor) -> tuple[EstimateStatus, float]:
    """The estimate's status and the factor its covariance is scaled by."""
    if check is None:
        return "prior", 1.0
    scale = nis.inconsistent_scale()
    if scale is not None:
        return "inconsistent", scale
    ambiguous = bool(check.found.alternatives(config.init.ambiguity_probability))
    return ("ambiguous" if ambiguous else "ok"), 1.0


def _spread(config: EkfConfig, inputs: RelativeInputs, check: Check | None, t: float) -> FloatArray:
    """The plausible placements' spread about the best's at ``t`` (2x2; zero before any)."""
    if check is None or not len(inputs.lv):
        return np.zeros((2, 2))
    lv = inputs.lv.at(t)
    q = np.array([lv.north, lv.east]) + model.correction_map(config, inputs, t) @ check.x
    return check.found.spread(q, config.init.ambiguity_probability, own=False)


def estimate(
    config: EkfConfig, inputs: RelativeInputs, x: FloatArray, p_state: FloatArray, t_last: float | None,
    check: Check | None, nis: NisMonitor, radii: RingRadii, t: float | None = None,
) -> RelativeEstimate:  # fmt: skip
    """The correction at ``t``, ``c = G x`` with covariance ``G P G^T``, and how far to trust it.

    The state is propagated forward from the last processed range (its
    process noise added) but never smoothed back: asked for an earlier
    time, the drift model maps its current state through ``G(t)`` and
    the offset model returns its current ``c``. Before the first placement
    this is the prior (``status="prior"``): ``c = 0`` and a covariance that
    grows with the distance. While the placement is ambiguous the spread of
    the plausible ones is added; when the innovations are inconsistent the
    covariance is scaled by the noise they show. The drift model's state
    covariance first loses what it claims along the state's own gauge beyond
    the prior's information there (:func:`.model.gauge_floored`): the filter's
    updates are projected off the gauge of its (re)start, which has turned
    since, so older linearisations had put information along the current one
    (on the robustness subset the final NEES was 12-301 per group, the error
    along the ring). The state, and so every gain, is the filter's own; only the
    reported covariance is floored. A covariance too long for
    the range ring is widened across it and the estimate is ambiguous
    (:mod:`.consistency`).

    Args:
        config: The filter's settings.
        inputs: Its DR tracks and ranges.
        x: Its state.
        p_state: Its state covariance, as of the last processed range.
        t_last: The last processed range's time (``None`` before any).
        check: Its newest global search (``None`` before the first placement).
        nis: Its NIS monitor.
        radii: The ranges' horizontal radii over time.
        t: Time (default: the last processed range's, else the newest FV DR time).

    Returns:
        The estimate.
    """
    t_ref = t_last if t_last is not None else model.start_time(inputs)
    if t is None:
        t = t_last if t_last is not None else (inputs.fv.last_t if len(inputs.fv) else t_ref)
    g = model.correction_map(config, inputs, t)
    own = p_state + model.process_noise(config, inputs, t_ref, t)
    c = g @ x
    status, scale = _status(config, check, nis)
    p, gauge = own, (model.unit_gauge(config, inputs, x) if status != "prior" else None)
    if gauge is not None:
        # No more known along the state's own gauge than the prior says (:func:`.model.gauge_floored`).
        p = model.gauge_floored(own, gauge, model.gauge_information(config, inputs, x, t))
    spread = _spread(config, inputs, check, t) if status == "ambiguous" else np.zeros((2, 2))
    cov = scale * (g @ p @ g.T) + spread
    if status != "prior":
        cov, bent = ring_widened(cov, radii.at(t))
        if not bent and p is not own:
            # The floor adds along the ring's tangent, but the filter's own covariance lies along its
            # (re)start's, a few degrees off: the sum is wider across the ring than either, which must
            # not clear the flag the filter's own earns (a straight run's mirror, NEES 22 unflagged).
            bent = ring_widened(scale * (g @ own @ g.T) + spread, radii.at(t))[1]
        status = "ambiguous" if bent and status == "ok" else status
    cov = 0.5 * (cov + cov.T)
    return RelativeEstimate(
        float(t), float(c[0]), float(c[1]),
        (float(cov[0, 0]), float(cov[0, 1]), float(cov[1, 0]), float(cov[1, 1])), status,
    )  # fmt: skip
