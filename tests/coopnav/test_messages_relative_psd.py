"""RelativeEstimate's closed-form PSD check decides as numpy's eigenvalues do."""

from __future__ import annotations

import numpy as np
import pytest

from coopnav.errors import MessageError
from coopnav.messages import RelativeEstimate

#: The check's own relative tolerance (messages.py): decisions are compared away from it.
_TOL = 1e-9


def test_the_closed_form_agrees_with_eigvalsh() -> None:
    rng = np.random.default_rng(11)
    decided = {True: 0, False: 0}
    for _ in range(2000):
        a = rng.standard_normal((2, 2)) * 10.0 ** rng.integers(-3, 4)
        cov = (a + a.T) / 2.0 + np.eye(2) * rng.uniform(-1.0, 1.0) * abs(a).max()
        smallest = float(np.linalg.eigvalsh(cov).min())
        scale = max(1.0, float(np.abs(cov).max()))
        if abs(smallest) < 10.0 * _TOL * scale:
            continue  # at the tolerance itself either rounding may decide
        flat = (float(cov[0, 0]), float(cov[0, 1]), float(cov[1, 0]), float(cov[1, 1]))
        psd = smallest >= 0.0
        decided[psd] += 1
        if psd:
            assert RelativeEstimate(0.0, 0.0, 0.0, flat).covariance == flat
        else:
            with pytest.raises(MessageError, match="not symmetric positive semi-definite"):
                RelativeEstimate(0.0, 0.0, 0.0, flat)
    assert min(decided.values()) > 100  # both kinds were checked
