"""Zero-order Sugeno fuzzy map that replaces sgn(s) in the FSMC (Section 3.2).

Seven triangular input sets NL NM NS Z PS PM PL with centres evenly spaced on
[-input_range, input_range] and half-base width ``width``; the outer sets are shoulders (they
stay at 1 beyond the range). Rule k: "s is X_k -> du is X_k", output singletons at evenly spaced
centres on [-output_range, output_range]; weighted-average defuzzification
du = sum(mu_k c_k) / sum(mu_k) (the printed Eq. 28 is garbled).

With the paper's numbers (range 5, width 5/3 = spacing, output range 5) the map is exactly the
identity on [-5, 5] and saturates at +-5 outside: FSMC is then a saturated linear reaching law.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

LABELS = ("NL", "NM", "NS", "Z", "PS", "PM", "PL")


@dataclass(frozen=True)
class FuzzyMap:
    """The fuzzy switching map. Defaults are the paper's (range 5, width 5/3, 7 sets)."""

    input_range: float = 5.0
    width: float = 5.0 / 3.0
    output_range: float = 5.0
    n_sets: int = 7
    #: explicit output singletons NL..PL (then ``output_range`` is not used); None: evenly
    #: spaced on [-output_range, output_range], the paper's
    singletons: tuple | None = None

    def __post_init__(self):
        self.validate()
        centres = np.linspace(-self.input_range, self.input_range, self.n_sets)
        singletons = (np.linspace(-self.output_range, self.output_range, self.n_sets)
                      if self.singletons is None else np.array(self.singletons, dtype=float))
        object.__setattr__(self, "_centres", (centres, singletons))
        object.__setattr__(self, "is_partition",
                           abs(self.width - self.spacing) <= 1e-12 * self.spacing)

    def validate(self) -> None:
        """Raise ValueError naming the parameter that makes the map undefined."""
        for name in ("input_range", "width", "output_range"):
            value = getattr(self, name)
            if not np.isfinite(value) or value <= 0:
                raise ValueError(f"fuzzy {name} = {value!r}: must be a finite number > 0")
        if self.n_sets < 2:
            raise ValueError(f"fuzzy n_sets = {self.n_sets!r}: must be >= 2")
        if self.singletons is not None and len(self.singletons) != self.n_sets:
            raise ValueError(f"fuzzy singletons = {self.singletons!r}: need {self.n_sets}")
        if self.width <= self.spacing / 2.0:
            raise ValueError(
                f"fuzzy width = {self.width!r}: must exceed half the set spacing "
                f"({self.spacing / 2:.6g}), or some inputs fire no rule")

    @property
    def spacing(self) -> float:
        """Distance between neighbouring input centres."""
        return 2.0 * self.input_range / (self.n_sets - 1)

    @property
    def input_centres(self) -> np.ndarray:
        """Centres of the input sets NL..PL."""
        return self._centres[0]

    @property
    def output_centres(self) -> np.ndarray:
        """Output singletons NL..PL."""
        return self._centres[1]

    def memberships(self, s) -> np.ndarray:
        """Membership degrees mu_k(s), shape s.shape + (n_sets,)."""
        c = self.input_centres
        s = np.asarray(s, dtype=float)[..., None]
        mu = np.abs(s - c)
        mu *= -1.0 / self.width
        mu += 1.0
        np.clip(mu, 0.0, 1.0, out=mu)
        mu[..., 0][s[..., 0] <= c[0]] = 1.0  # shoulders
        mu[..., -1][s[..., 0] >= c[-1]] = 1.0
        return mu

    def __call__(self, s) -> np.ndarray:
        """Defuzzified output du(s), elementwise, same shape as s.

        When the width equals the spacing (``is_partition``, the paper's map) the memberships
        sum to 1 everywhere and the weighted average is exactly linear interpolation between
        the singletons, which is what is evaluated then."""
        if self.is_partition:  # same numbers as the general formula, 10x faster
            return np.interp(s, self.input_centres, self.output_centres)
        return self.weighted_average(s)

    def weighted_average(self, s) -> np.ndarray:
        """The general zero-order Sugeno output sum(mu_k c_k) / sum(mu_k)."""
        mu = self.memberships(s)
        return (mu @ self.output_centres) / mu.sum(axis=-1)
