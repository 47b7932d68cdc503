"""The relative correction of two chains at any time, and its covariance: what the views report.

The correction at ``t`` is ``e_LV(t) - e_FV(t)`` with each vehicle's error
``e = estimated position - DR position``. At a keyframe it is the node's
position minus the DR it was made from; after the keyframe at or before ``t``
the DR increment is turned by the node's estimated heading error. The
covariance maps the two nodes' joint marginal through that function's Jacobian.
"""

from __future__ import annotations

import math

import gtsam
import numpy as np

from coopnav.estimators.graph.core import PoseGraph
from coopnav.estimators.track import DrTrack
from coopnav.frames import FloatArray
from coopnav.messages import RelativeEstimate


def _error(
    core: PoseGraph, values: gtsam.Values, name: str, track: DrTrack, when: float
) -> tuple[float, float, int, tuple[float, float, float], tuple[float, float, float]]:
    """One vehicle's DR error at ``when``, its node's key and the error's Jacobian rows in that node."""
    chain = core.chains[name]
    i = chain.index(when)
    pose = core.pose(values, chain.keys[i])
    node_dr, now_dr = chain.dr[i], track.at(when)
    theta = pose.theta()
    # The DR ahead of the node, turned by the node's heading error (zero at the node itself).
    cd, sd = math.cos(theta - node_dr.heading), math.sin(theta - node_dr.heading)
    a_north, a_east = now_dr.north - node_dr.north, now_dr.east - node_dr.east
    r_north, r_east = cd * a_north - sd * a_east, sd * a_north + cd * a_east
    e_north = pose.x() - node_dr.north + r_north - a_north
    e_east = pose.y() - node_dr.east + r_east - a_east
    # Position perturbations live in the pose's body frame; the heading one turns the carried increment.
    ct, st = math.cos(theta), math.sin(theta)
    return e_north, e_east, chain.keys[i], (ct, -st, -r_east), (st, ct, r_north)


def relative_estimate(
    core: PoseGraph, values: gtsam.Values, ends: tuple[tuple[str, DrTrack], tuple[str, DrTrack]], when: float
) -> RelativeEstimate:
    """The correction of ``ends`` (LV first, FV second) at ``when``.

    Args:
        core: The graph.
        values: Its solution.
        ends: ``(name, DR track)`` of the LV and of the FV; both must have chains.
        when: Time (s).

    Returns:
        The estimate.
    """
    return relative_estimate_and_lv(core, values, ends, when)[0]


def relative_estimate_and_lv(
    core: PoseGraph, values: gtsam.Values, ends: tuple[tuple[str, DrTrack], tuple[str, DrTrack]], when: float
) -> tuple[RelativeEstimate, FloatArray]:
    """:func:`relative_estimate`, and the LV's estimated position then (its DR plus its estimated error)."""
    (lv_name, lv_track), (fv_name, fv_track) = ends
    # Scalar arithmetic and one 2x6 Jacobian written out, not 2x2 numpy products or rows gathered in
    # loops: a batch log asks this once per range (24 h: 5760 times). The FV's rows enter negated.
    ln, le, lv_key, (la, lb, lc), (ld, lf, lg) = _error(core, values, lv_name, lv_track, when)
    fn, fe, fv_key, (fa, fb, fc), (fd, ff, fg) = _error(core, values, fv_name, fv_track, when)
    here = lv_track.at(when)
    jac = np.array(((la, lb, lc, -fa, -fb, -fc), (ld, lf, lg, -fd, -ff, -fg)))
    nn, ne, en, ee = (jac @ core.solver.joint_covariance([lv_key, fv_key]) @ jac.T).ravel().tolist()
    off = (ne + en) / 2.0  # the symmetric part: the diagonal is its own
    estimate = RelativeEstimate(float(when), ln - fn, le - fe, (nn, off, off, ee))
    return estimate, np.array([here.north + ln, here.east + le])
