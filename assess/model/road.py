"""Road profiles: smooth, ISO 8608 random profiles, and measured ones.

Convention: r(x) is the road elevation, m, positive upward, at x measured from the left
support in the direction of travel (negative on the approach). A bump (r > 0) compresses the
tyre (Eq. 5).

ISO 8608 (the default convention, ``ISO8608``)
-----------------------------------------------
One-sided displacement power spectral density in spatial frequency n (cycles/m),

    G_d(n) = G_d(n_0) (n / n_0)^(-w),   n_0 = 0.1 cycles/m,  w = 2,

so that the profile variance is the integral of G_d over n. Class values G_d(n_0) are the
geometric means of ISO 8608's ranges: A 16, B 64, C 256, D 1024, E 4096, F 16384, G 65536,
H 262144 (x 1e-6 m^3). A profile is a sum of harmonics with independent uniform random phases,

    r(x) = sum_k sqrt(2 G_d(n_k) dn) cos(2 pi n_k x + phi_k),

over the band n_min <= n_k <= n_max (default 0.01 to 10 cycles/m: wavelengths 100 m to 0.1 m)
at spacing dn = 1 / (record length), evaluated by an inverse real FFT.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np

from assess.errors import ConfigError, ProfileCoverageError, check_positive

__all__ = ["CANTERO2009", "CONVENTIONS", "ISO8608", "ISO_CLASSES", "ProfileConvention",
           "RoadProfile", "convention", "iso8608_profile", "smooth_road"]

# G_d(n_0), m^3, geometric mean of each ISO 8608 class.
ISO_CLASSES: dict[str, float] = {c: 16e-6 * 4.0**i for i, c in enumerate("ABCDEFGH")}


@dataclass(frozen=True)
class ProfileConvention:
    """How a road class becomes a random profile (the knobs ISO 8608 leaves open).

    Parameters
    ----------
    name : str
    n0 : float
        Reference spatial frequency, cycles/m.
    waviness : float
        Exponent w of the PSD.
    n_min, n_max : float
        Spatial frequency band, cycles/m.
    class_scale : float
        Multiplier on the ISO class value G_d(n_0) (1 = geometric mean of the class range).
    dx : float
        Spacing of the generated profile, m.
    patch_length : float
        Length of the tyre contact patch, m: the profile a tyre feels is the moving average
        of the road over this length (0 = point contact).
    """

    name: str = "iso8608"
    n0: float = 0.1
    waviness: float = 2.0
    n_min: float = 0.01
    n_max: float = 10.0
    class_scale: float = 1.0
    dx: float = 0.01
    patch_length: float = 0.0

    def __post_init__(self) -> None:
        check_positive("profile n0", self.n0, "cycles/m")
        check_positive("profile n_min", self.n_min, "cycles/m")
        check_positive("profile dx", self.dx, "m")
        check_positive("profile patch length", self.patch_length, "m", allow_zero=True)
        if not self.n_max > self.n_min:
            raise ConfigError(
                f"profile band n_max = {self.n_max:g} cycles/m must exceed n_min = "
                f"{self.n_min:g} cycles/m"
            )
        if self.n_max > 0.5 / self.dx:
            raise ConfigError(
                f"profile n_max = {self.n_max:g} cycles/m is above the Nyquist frequency "
                f"{0.5 / self.dx:g} cycles/m of dx = {self.dx:g} m"
            )


ISO8608 = ProfileConvention()

# The convention the paper's rough-road tables imply (docs/STUDIES.md): the ISO 8608 PSD with
# twice the geometric-mean class value - equivalently the upper bound of each ISO class, or
# harmonic amplitudes sqrt(4 G_d dn) (a two-sided PSD read as one-sided).
CANTERO2009 = ProfileConvention(name="cantero2009", class_scale=2.0)

CONVENTIONS: dict[str, ProfileConvention] = {"iso8608": ISO8608, "cantero2009": CANTERO2009}


def convention(name: str) -> ProfileConvention:
    """The named road-profile convention ('iso8608' or 'cantero2009')."""
    try:
        return CONVENTIONS[name]
    except KeyError:
        raise ConfigError(
            f"convention = {name!r}: allowed are " + ", ".join(CONVENTIONS)
        ) from None


@dataclass(frozen=True, eq=False)
class RoadProfile:
    """A road elevation profile r(x), linearly interpolated between its points.

    Parameters
    ----------
    x : ndarray, shape (n,)
        Strictly increasing positions, m.
    r : ndarray, shape (n,)
        Elevation, m, positive upward.
    name : str
    """

    x: np.ndarray
    r: np.ndarray
    name: str = "profile"

    def __post_init__(self) -> None:
        x = np.asarray(self.x, dtype=float)
        r = np.asarray(self.r, dtype=float)
        if x.ndim != 1 or r.shape != x.shape or x.size < 2:
            raise ConfigError(
                f"road profile {self.name}: x and r must be 1-D of the same length >= 2, got "
                f"shapes {x.shape} and {r.shape}"
            )
        if not (np.all(np.isfinite(x)) and np.all(np.isfinite(r))):
            bad = int(np.flatnonzero(~(np.isfinite(x) & np.isfinite(r)))[0])
            raise ConfigError(f"road profile {self.name}: non-finite value at row {bad}")
        dx = np.diff(x)
        if np.any(dx <= 0):
            i = int(np.flatnonzero(dx <= 0)[0])
            raise ConfigError(
                f"road profile {self.name}: x_m must increase strictly, but x[{i + 1}] = "
                f"{x[i + 1]:g} m follows x[{i}] = {x[i]:g} m"
            )
        object.__setattr__(self, "x", x)
        object.__setattr__(self, "r", r)
        h = (x[-1] - x[0]) / (x.size - 1)
        uniform = bool(np.all(np.abs(dx - h) <= 1e-9 * max(1.0, abs(h))))
        object.__setattr__(self, "_h", h if uniform else 0.0)

    @property
    def is_smooth(self) -> bool:
        return bool(np.all(self.r == 0.0))

    def elevation(self, x: np.ndarray) -> np.ndarray:
        """r at positions x, m (linear interpolation; held constant past the ends)."""
        if not self._h:
            return np.interp(x, self.x, self.r)
        x = np.asarray(x, dtype=float)
        out = np.empty(x.size)
        _interp_uniform(self.x[0], self._h, self.r, x.ravel(), out)
        return out.reshape(x.shape)

    def elevation_along(self, x0: np.ndarray, speed: float, dt: float, n: int,
                        t_offset: float = 0.0, out: np.ndarray | None = None) -> np.ndarray:
        """r under axles moving at ``speed`` from ``x0``: r(x0_i + speed (k dt + t_offset))
        for k = 0..n-1, shape (n, n_axles), written into ``out`` if given.

        The same numbers as :meth:`elevation` at those positions.
        """
        x0 = np.ascontiguousarray(x0, dtype=float)
        if out is None:
            out = np.empty((n, x0.size))
        if self._h:
            _along_uniform(self.x[0], self._h, self.r, x0, float(speed), float(dt), int(n),
                           float(t_offset), out)
        else:
            t = dt * np.arange(n) + t_offset
            out[...] = np.interp(x0[None, :] + speed * t[:, None], self.x, self.r)
        return out

    def check_covers(self, x_min: float, x_max: float) -> None:
        """Raise :class:`ProfileCoverageError` unless [x_min, x_max] lies inside the profile."""
        tol = 1e-9
        missing = []
        if x_min < self.x[0] - tol:
            missing.append(f"{x_min:.3f} to {self.x[0]:.3f} m")
        if x_max > self.x[-1] + tol:
            missing.append(f"{self.x[-1]:.3f} to {x_max:.3f} m")
        if missing:
            raise ProfileCoverageError(
                f"road profile {self.name} covers x = {self.x[0]:.3f} to {self.x[-1]:.3f} m but "
                f"the axles travel from {x_min:.3f} to {x_max:.3f} m: missing "
                + " and ".join(missing)
            )


@numba.njit(cache=True)
def _interp1(x_first, h, r, x):
    """Linear interpolation on a uniform grid, held constant past the ends."""
    u = (x - x_first) / h
    last = r.shape[0] - 1
    if u <= 0.0:
        return r[0]
    if u >= last:
        return r[last]
    j = int(u)
    if j >= last:
        j = last - 1
    w = u - j
    return (1.0 - w) * r[j] + w * r[j + 1]


@numba.njit(cache=True)
def _interp_uniform(x_first, h, r, x, out):
    for k in range(x.shape[0]):
        out[k] = _interp1(x_first, h, r, x[k])


@numba.njit(cache=True)
def _along_uniform(x_first, h, r, x0, speed, dt, n, t_offset, out):
    for k in range(n):
        t = k * dt + t_offset
        for i in range(x0.shape[0]):
            out[k, i] = _interp1(x_first, h, r, x0[i] + speed * t)


def smooth_road(x_min: float = -1e6, x_max: float = 1e6) -> RoadProfile:
    """A perfectly smooth road (r = 0 everywhere)."""
    return RoadProfile(np.array([x_min, x_max]), np.zeros(2), name="smooth")


def iso8608_profile(
    road_class: str,
    x_start: float,
    x_end: float,
    rng: np.random.Generator,
    convention: ProfileConvention = ISO8608,
) -> RoadProfile:
    """A random ISO 8608 profile of class A-H covering [x_start, x_end], m.

    Parameters
    ----------
    road_class : str
        'A' to 'H'.
    x_start, x_end : float
        Stretch to cover, m.
    rng : numpy.random.Generator
        Source of the random phases.
    convention : ProfileConvention
        PSD convention, band and spacing (module docstring).
    """
    cls = str(road_class).upper()
    if cls not in ISO_CLASSES:
        raise ConfigError(
            f"road class = {road_class!r}: allowed are smooth or ISO 8608 classes "
            + ", ".join(ISO_CLASSES)
        )
    if not x_end > x_start:
        raise ConfigError(f"profile stretch {x_start:g} to {x_end:g} m is empty")
    c = convention
    n_pts = int(math.ceil((x_end - x_start) / c.dx)) + 1
    N = 1 << max(4, (n_pts - 1).bit_length())  # FFT length, a power of two
    length = N * c.dx
    k = np.arange(N // 2 + 1)
    n = k / length  # spatial frequencies, cycles/m
    dn = 1.0 / length
    band = (n >= c.n_min) & (n <= c.n_max)
    Gd = np.zeros_like(n)
    Gd[band] = ISO_CLASSES[cls] * c.class_scale * (n[band] / c.n0) ** (-c.waviness)
    amp = np.sqrt(2.0 * Gd * dn)  # amplitude of each harmonic, m
    phi = rng.uniform(0.0, 2.0 * math.pi, size=n.size)
    # irfft(X)[m] = sum_k A_k cos(2 pi k m / N + phi_k) when X_k = (N/2) A_k e^{i phi_k}
    X = 0.5 * N * amp * np.exp(1j * phi)
    r = np.fft.irfft(X, n=N)
    if c.patch_length > 0.0:
        # moving average over the patch: multiply each harmonic by sinc(n a) (circular on the
        # FFT record, which is longer than the stretch kept)
        X = X * np.sinc(n * c.patch_length)
        r = np.fft.irfft(X, n=N)
    r = r[:n_pts]
    x = x_start + c.dx * np.arange(n_pts)
    return RoadProfile(x, r, name=f"ISO 8608 class {cls} ({c.name})")
