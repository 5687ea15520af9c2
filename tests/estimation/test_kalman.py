"""The compiled filter and smoother (assess.estimation.kalman) against filterpy's
``batch_filter`` / ``rts_smoother``, the definition of the filter, on the estimator's own
model: a simulated crossing of 16 gauges, a truck and a car meeting on the span (so that
the axle forces of two vehicles and both lanes' geometry enter F and H).

The two compute the same posterior by different sums (scalar updates per gauge against a
joint update, the transition's structure against dense products), so they agree to
round-off: 1e-9 is far above the round-off the conditioning allows, far below any change of
the model. The state mixes units over 20 orders of magnitude (modal coordinates of 1e-3 m,
static loads of 1e5 N, strain zeros of 1e-6), so each difference is measured in the
reference's own standard deviations (means) and correlations (covariances). Measured: the
filter within 6e-12, the smoother within 5e-11."""

import numpy as np
import pytest
from filterpy.kalman import batch_filter, rts_smoother

from assess.estimation import EstimatorModel, group_axles
from assess.estimation import crossing as xc
from assess.estimation.kalman import filter_steps, smooth
from assess.estimation.statespace import measurement_matrix, transition
from assess.model import beam_preset
from sensors.daq import MeasurementModel
from sensors.gauges import default_layout
from sensors.simulator import BridgeSimulation, TrafficSpec, record_arrays

TOL = 1e-9


@pytest.fixture(scope="module")
def case():
    b = beam_preset(25)
    g = default_layout(b, 16)
    sim = BridgeSimulation("k", b, g, TrafficSpec("fleet", 1, road="A"),
                           MeasurementModel(noise_ue=1.0), seed=31)
    t, y, entry, exit_, _ = record_arrays(list(sim.events()))
    model = EstimatorModel(b, g.positions, g.depth)
    (ent, ext), = group_axles(entry, exit_)
    sel = (t >= ent[0] - 1.0) & (t <= ext[-1] + 0.02)
    # a second vehicle the other way, its two axles 1 s behind the truck's first
    ent2 = ent[0] + 1.0 + np.array([0.0, 0.1])
    ext2 = ent2 + 25.0 / 25.0
    vehicles = [(ent, ext, "forward"), (ent2, ext2, "backward")]
    return model, t[sel], y[sel], vehicles


def _matrices(model, t, y, vehicles, fsd):
    """The filter's inputs as the estimator builds them (block means of 4 samples)."""
    k = 4
    n = (len(t) // k) * k
    tm = t[:n].reshape(-1, k).mean(axis=1)
    ym = y[:n].reshape(-1, k, y.shape[1]).mean(axis=1)
    dt = float(tm[1] - tm[0])
    pos, vel, _ = xc._event_axles(vehicles, model.beam.span, tm)
    zero = xc.quiet_zero(tm, ym, np.full(ym.shape, k), float(vehicles[0][0][0]))
    Fs, Q = transition(model, dt, pos + 0.5 * dt * vel, force_sd=fsd, zeros=True)
    Hs = measurement_matrix(model, pos, zeros=True)
    N, na, G = model.modes, pos.shape[1], y.shape[1]
    dim = 2 * N + 2 * na + G
    x0 = np.zeros(dim)
    x0[2 * N:2 * N + na] = model.load_prior[0]
    P0 = np.diag(np.r_[np.full(N, 1e-6), np.full(N, 1e-4),
                       np.full(na, model.load_prior[1] ** 2), np.full(na, fsd**2),
                       np.full(G, model.zero_sd**2)])
    r = np.full(ym.shape, 1e-12 / k)
    r[200:230, 3] = 1e12 * 1e-12  # a gauge silent for a while: no information
    return x0, P0, ym - zero, Fs, Q, Hs, r


def _reference(x0, P0, z, Fs, Q, Hs, r):
    """filterpy's filter and smoother, run on the state in units of its prior standard
    deviations (s = D u, D = diag(sqrt(P0))): the same model, but its smoother inverts the
    predicted covariance as it is, which on the state in its own units (condition number
    about 1e20) costs 1e-9 of a standard deviation to round-off by itself (measured: 1.1e-9
    against the same recursion with an equilibrated solve)."""
    D = np.sqrt(np.diag(P0))
    Di = 1.0 / D
    Fu = Fs * Di[:, None] * D[None, :]
    Hu = Hs * D
    Qu = Q * Di[:, None] * Di[None, :]
    Rs = r[:, :, None] * np.eye(r.shape[1])
    Pu0 = P0 * Di[:, None] * Di[None, :]
    Xf, Pf, Xp, Pp = batch_filter((x0 * Di)[:, None], Pu0, z[:, :, None], Fu,
                                  np.broadcast_to(Qu, Fu.shape), Hu, Rs, update_first=True)
    # log p(z_k | z_0..z_k-1) from the priors of each step
    prior_x = np.concatenate([(x0 * Di)[None], Xp[:-1, :, 0]])
    prior_P = np.concatenate([Pu0[None], Pp[:-1]])
    v = z - np.einsum("tgd,td->tg", Hu, prior_x)
    S = Hu @ prior_P @ np.swapaxes(Hu, 1, 2) + Rs
    ll = -0.5 * (np.einsum("tg,tg->", v, np.linalg.solve(S, v[..., None])[..., 0])
                 + np.linalg.slogdet(S)[1].sum())
    Xs, Ps, Ks, _ = rts_smoother(Xf, Pf, Fu, np.broadcast_to(Qu, Fu.shape))
    DD = D[:, None] * D[None, :]
    # back to the state's units (K maps a deviation at k + 1 to one at k: D K D^-1)
    return (Xf[:, :, 0] * D, Pf * DD, Pp * DD, ll, Xs[:, :, 0] * D, Ps * DD,
            Ks * D[:, None] * Di[None, :])


def _close_means(a, b, P):
    """|a - b| in standard deviations of P (per step and state)."""
    sd = np.sqrt(np.diagonal(P, axis1=-2, axis2=-1))
    return float(np.max(np.abs(a - b) / sd))


def _close_cov(a, b, P):
    """|a - b| as a correlation: D^-1 (a - b) D^-1, D the standard deviations of P."""
    sd = np.sqrt(np.diagonal(P, axis1=-2, axis2=-1))
    return float(np.max(np.abs(a - b) / (sd[..., :, None] * sd[..., None, :])))


def test_filter_and_smoother_equal_filterpy(case):
    model, t, y, vehicles = case
    args = _matrices(model, t, y, vehicles, model.force_sd[1])
    Xf_r, Pf_r, Pp_r, ll_r, Xs_r, Ps_r, Ks_r = _reference(*args)
    x0, P0, z, Fs, Q, Hs, r = args
    x, P = x0.copy(), P0.copy()
    Xf, Pf, Pp, ll = filter_steps(x, P, z, Fs, Q, Hs, r)
    assert _close_means(Xf, Xf_r, Pf_r) < TOL
    assert _close_cov(Pf, Pf_r, Pf_r) < TOL
    assert _close_cov(Pp, Pp_r, Pp_r) < TOL
    assert ll == pytest.approx(ll_r, rel=TOL)
    # the run is left at the next step's prior, so that it can go on in pieces
    np.testing.assert_allclose(P, Pp[-1], rtol=0, atol=0)
    sm = smooth(Xf, Pf, Pp, Fs)
    assert _close_means(sm.X, Xs_r, Ps_r) < TOL
    n_t = len(z)
    for n1, n2 in [(300, 420), (420, 300), (n_t - 1, 10), (250, 250)]:
        P1, P2, C12 = sm.covariances(n1, n2)
        assert _close_cov(P1, Ps_r[n1], Ps_r[n1]) < TOL
        assert _close_cov(P2, Ps_r[n2], Ps_r[n2]) < TOL
        lo, hi = min(n1, n2), max(n1, n2)
        C = Ps_r[hi]
        for k in range(hi - 1, lo - 1, -1):
            C = Ks_r[k] @ C  # Cov(s_lo, s_hi) = K_lo ... K_hi-1 Ps_hi
        C = C if n1 <= n2 else C.T
        sd1, sd2 = np.sqrt(np.diag(Ps_r[n1])), np.sqrt(np.diag(Ps_r[n2]))
        assert float(np.max(np.abs(C12 - C) / np.outer(sd1, sd2))) < TOL


def test_a_run_in_pieces_equals_one_run(case):
    """The filter can run as the data come: two calls, the second from the state the first
    left, give the same result as one (bit for bit: the same sums in the same order)."""
    model, t, y, vehicles = case
    x0, P0, z, Fs, Q, Hs, r = _matrices(model, t, y, vehicles, model.force_sd[0])
    one = filter_steps(x0.copy(), P0.copy(), z, Fs, Q, Hs, r)
    x, P = x0.copy(), P0.copy()
    a = filter_steps(x, P, z[:333], Fs[:333], Q, Hs[:333], r[:333])
    b = filter_steps(x, P, z[333:], Fs[333:], Q, Hs[333:], r[333:])
    np.testing.assert_array_equal(np.concatenate([a[1], b[1]]), one[1])
    np.testing.assert_array_equal(np.concatenate([a[0], b[0]]), one[0])
    assert a[3] + b[3] == pytest.approx(one[3], rel=1e-12)


def test_the_estimators_run_equals_one_filterpy_run(case):
    """The estimate filters the steps before the first axle once for every dynamic-force
    level and goes on from there at each; the result is the same as filterpy over the
    whole record at the chosen level (the level of highest likelihood)."""
    model, t, y, vehicles = case
    f = xc._forward(model, t, y, vehicles, 1e-6, 4, model.force_sd)
    lls = {}
    for fsd in model.force_sd:
        x0, P0, z, Fs, Q, Hs, r = _matrices(model, t, y, vehicles, fsd)
        r[200:230, 3] = 1e-12 / 4  # (no silent gauge in the estimator's record)
        ref = _reference(x0, P0, z, Fs, Q, Hs, r)
        lls[fsd] = ref[3]
        if fsd == f["force_sd"]:
            chosen = ref
    assert f["force_sd"] == max(lls, key=lls.get)
    Xf_r, Pf_r, Pp_r = chosen[:3]
    assert _close_means(f["Xf"], Xf_r, Pf_r) < TOL
    assert _close_cov(f["Pf"], Pf_r, Pf_r) < TOL
    assert _close_cov(f["Pp"], Pp_r, Pp_r) < TOL
