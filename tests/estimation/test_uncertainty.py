"""The stated uncertainty: exact smoother covariances, and calibration against truth."""

import numpy as np
import pytest
from filterpy.kalman import batch_filter, rts_smoother

from assess.estimation import EstimatorModel, estimate_crossing, group_axles
from assess.estimation.kalman import filter_steps, smooth
from assess.model import beam_preset
from sensors.daq import MeasurementModel
from sensors.gauges import default_layout
from sensors.simulator import BridgeSimulation, TrafficSpec, record_arrays


def test_smoothed_cross_covariance_equals_the_joint_posterior(rng):
    """The smoothed covariances and the lag cross-covariance (from the smoother gains) of
    the compiled smoother, and filterpy's, against the exact joint Gaussian posterior of a
    small linear system (batch least squares in information form): the three are
    algebraically equal, so they must agree to round-off (1e-9 relative)."""
    n, d, m = 6, 3, 2
    F = [np.eye(d) + 0.1 * rng.standard_normal((d, d)) for _ in range(n)]
    Q = np.diag([0.2, 0.1, 0.3])
    H = [rng.standard_normal((m, d)) for _ in range(n)]
    R = 0.5 * np.eye(m)
    P0 = np.eye(d)
    z = rng.standard_normal((n, m, 1))
    Xf, Pf, _, _ = batch_filter(np.zeros((d, 1)), P0, z, F, [Q] * n, H, [R] * n,
                                update_first=True)
    _, Ps, Ks, _ = rts_smoother(Xf, Pf, F, [Q] * n)
    Xf, Pf, Pp, _ = filter_steps(np.zeros(d), P0.copy(), z[:, :, 0], np.array(F), Q,
                                 np.array(H), np.full((n, m), 0.5))
    fast = smooth(Xf, Pf, Pp, np.array(F))
    # joint prior precision of x_0..x_{n-1}: x_{k+1} = F_k x_k + w_k
    A = np.zeros((n * d, n * d))
    Qi, P0i, Ri = np.linalg.inv(Q), np.linalg.inv(P0), np.linalg.inv(R)
    A[:d, :d] += P0i
    for k in range(n - 1):
        i, j = slice(k * d, (k + 1) * d), slice((k + 1) * d, (k + 2) * d)
        A[i, i] += F[k].T @ Qi @ F[k]
        A[j, j] += Qi
        A[i, j] -= F[k].T @ Qi
        A[j, i] -= Qi @ F[k]
    for k in range(n):
        i = slice(k * d, (k + 1) * d)
        A[i, i] += H[k].T @ Ri @ H[k]
    C = np.linalg.inv(A)
    def block(n1, n2):
        return C[n1 * d:(n1 + 1) * d, n2 * d:(n2 + 1) * d]

    for n1, n2 in [(0, 5), (2, 3), (4, 1), (3, 3)]:
        lo, hi = min(n1, n2), max(n1, n2)
        A = Ps[hi]
        for k in range(hi - 1, lo - 1, -1):
            A = Ks[k] @ A
        np.testing.assert_allclose(A if n1 <= n2 else A.T, block(n1, n2), rtol=1e-9,
                                   atol=1e-12)
        P1, P2, C12 = fast.covariances(n1, n2)
        np.testing.assert_allclose(C12, block(n1, n2), rtol=1e-9, atol=1e-12)
        np.testing.assert_allclose(P1, block(n1, n1), rtol=1e-9, atol=1e-12)
        np.testing.assert_allclose(P2, block(n2, n2), rtol=1e-9, atol=1e-12)


@pytest.fixture(scope="module")
def scored():
    """8 crossings on each of 4 class A roads, 1 microstrain, seeds 23-26 (neither the
    development seeds 5-8 the interval scales were fitted on, nor the benchmark's 101).
    Several roads, because the crossings of one road share part of their error: its
    profile under the bridge biases the dynamic forces of every truck alike."""
    b = beam_preset(25)
    g = default_layout(b, 7)
    model = EstimatorModel(b, g.positions, g.depth)
    out = []
    for seed in (23, 24, 25, 26):
        sim = BridgeSimulation("c", b, g, TrafficSpec("fleet", 8, road="A"),
                               MeasurementModel(noise_ue=1.0), seed=seed)
        t, y, entry, exit_, truths = record_arrays(list(sim.events()))
        for (ent, ext), tr in zip(group_axles(entry, exit_), truths, strict=True):
            sel = (t >= ent[0] - 1.0) & (t <= ext[-1] + 0.02)
            out.append((estimate_crossing(model, t[sel], y[sel], ent, ext, 1e-6), tr))
    return out


@pytest.mark.parametrize("name, truth_key", [("fdaf", "fdaf"), ("daf", "daf"),
                                             ("safety_coefficient", "safety_coefficient"),
                                             ("gross_weight", "gvw_N")])
def test_stated_95_percent_intervals_are_calibrated(scored, name, truth_key):
    """The 95 % intervals hold the truth in at least 80 % of 32 crossings (the goal is
    90-98 %, measured over 200 crossings in docs/ACCURACY.md; with 32 independent crossings
    a true 95 % coverage falls below 80 % with probability < 0.5 %), and they are not
    inflated. With z = error / sd, a calibrated normal error has median |z| 0.67 and rms z
    1.0; measured here: median 0.47-0.87, rms 0.80-1.19 over the four quantities. Intervals
    twice too wide (covariance 4x) halve both (median 0.24-0.44, rms 0.40-0.59), so the
    bounds median |z| >= 0.35 and rms z >= 0.65 sit between the two, with the margin that 32
    crossings sharing four roads' biases need (docs/ACCURACY.md, "Coverage")."""
    z = np.array([(getattr(e, name) - tr[truth_key])
                  / (e.interval(name)[1] - getattr(e, name)) * 1.959964 for e, tr in scored])
    assert np.mean(np.abs(z) <= 1.959964) >= 0.80
    assert np.median(np.abs(z)) >= 0.35, "intervals inflated: the errors are small in them"
    assert np.sqrt(np.mean(z**2)) >= 0.65, "intervals inflated: the errors are small in them"


def test_intervals_are_symmetric_about_the_estimate(scored):
    """interval() is the estimate -/+ 1.96 sd, and at z = 1 it is the sd itself."""
    for e, _ in scored:
        for name, sd in (("fdaf", e.fdaf_sd), ("daf", e.daf_sd),
                         ("safety_coefficient", e.safety_sd),
                         ("gross_weight", e.gross_weight_sd)):
            lo, hi = e.interval(name)
            v = getattr(e, name)
            assert sd > 0
            assert hi - v == pytest.approx(v - lo, rel=1e-9)
            assert hi - v == pytest.approx(1.959964 * sd, rel=1e-9)
            assert e.interval(name, 1.0)[1] - v == pytest.approx(sd, rel=1e-9)


def test_cop_interval_holds_the_true_cop(scored):
    """The COP interval (sections within 1.96 sd of the maximum) holds the estimate and the
    true COP in at least 80 % of crossings, and is as narrow as the COP's measured error
    allows: docs/ACCURACY.md puts the COP within 1.0 m of the truth in 95 % of crossings
    (class A, 1 microstrain), so a 95 % interval about +/- 1 m wide is what the error
    needs; its median width must stay under 2.0 m (measured 0.95 m). Each crossing's width
    comes from its own envelope: the widths differ (measured 0.45-3.35 m), where a fixed
    +/- margin would give one width for all."""
    inside = [e.cop_interval[0] <= tr["cop_m"] <= e.cop_interval[1] for e, tr in scored]
    width = np.array([e.cop_interval[1] - e.cop_interval[0] for e, tr in scored])
    assert all(e.cop_interval[0] <= e.cop <= e.cop_interval[1] for e, _ in scored)
    assert np.mean(inside) >= 0.80
    assert np.median(width) <= 2.0
    assert width.max() >= 2 * width.min(), "one width for every crossing: not its envelope"
