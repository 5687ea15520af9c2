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

import numpy as np

from assess.errors import ConfigError, ProfileCoverageError, check_positive

__all__ = ["ISO8608", "ISO_CLASSES", "ProfileConvention", "RoadProfile", "iso8608_profile",
           "smooth_road"]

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
    """

    name: str = "iso8608"
    n0: float = 0.1
    waviness: float = 2.0
    n_min: float = 0.01
    n_max: float = 10.0
    class_scale: float = 1.0
    dx: float = 0.01

    def __post_init__(self) -> None:
        check_positive("profile n0", self.n0, "cycles/m")
        check_positive("profile n_min", self.n_min, "cycles/m")
        check_positive("profile dx", self.dx, "m")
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

    @property
    def is_smooth(self) -> bool:
        return bool(np.all(self.r == 0.0))

    def elevation(self, x: np.ndarray) -> np.ndarray:
        """r at positions x, m (linear interpolation; held constant past the ends)."""
        return np.interp(x, self.x, self.r)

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
    r = np.fft.irfft(X, n=N)[:n_pts]
    x = x_start + c.dx * np.arange(n_pts)
    return RoadProfile(x, r, name=f"ISO 8608 class {cls} ({c.name})")
