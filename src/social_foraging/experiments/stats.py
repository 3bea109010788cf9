"""Small statistics for the study: confidence intervals, Welch's t-test, convergence points.

Implemented here (stdlib + numpy) so the study needs no scipy. Student's t distribution comes from
the regularized incomplete beta function (continued fraction, Lentz's method).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

_BETA_EPS = 1e-15
_BETA_MAX_ITER = 500


def _beta_continued_fraction(a: float, b: float, x: float) -> float:
    # Lentz's evaluation of the continued fraction of I_x(a, b); converges fast for x < (a+1)/(a+b+2).
    tiny = 1e-300
    c = 1.0
    d = 1.0 - (a + b) * x / (a + 1.0)
    d = tiny if abs(d) < tiny else d
    d = 1.0 / d
    h = d
    for m in range(1, _BETA_MAX_ITER + 1):
        m2 = 2 * m
        for numerator in (
            m * (b - m) * x / ((a + m2 - 1.0) * (a + m2)),
            -(a + m) * (a + b + m) * x / ((a + m2) * (a + m2 + 1.0)),
        ):
            d = 1.0 + numerator * d
            d = tiny if abs(d) < tiny else d
            c = 1.0 + numerator / c
            c = tiny if abs(c) < tiny else c
            d = 1.0 / d
            h *= d * c
        if abs(d * c - 1.0) < _BETA_EPS:
            break
    return h


def regularized_incomplete_beta(a: float, b: float, x: float) -> float:
    """I_x(a, b) for a, b > 0 and x in [0, 1]."""
    if x <= 0.0:
        return 0.0
    if x >= 1.0:
        return 1.0
    log_front = math.lgamma(a + b) - math.lgamma(a) - math.lgamma(b) + a * math.log(x) + b * math.log1p(-x)
    front = math.exp(log_front)
    if x < (a + 1.0) / (a + b + 2.0):
        return front * _beta_continued_fraction(a, b, x) / a
    return 1.0 - front * _beta_continued_fraction(b, a, 1.0 - x) / b


def student_t_cdf(t: float, df: float) -> float:
    """P(T <= t) for Student's t with ``df`` degrees of freedom (df may be fractional)."""
    if math.isinf(df):
        return 0.5 * math.erfc(-t / math.sqrt(2.0))
    tail = 0.5 * regularized_incomplete_beta(df / 2.0, 0.5, df / (df + t * t))
    return 1.0 - tail if t > 0 else tail


def student_t_quantile(p: float, df: float) -> float:
    """The t value with P(T <= t) = p, by bisection on the CDF (p in (0, 1))."""
    if not 0.0 < p < 1.0:
        raise ValueError(f"quantile probability must be in (0, 1), got {p}")
    if p < 0.5:
        return -student_t_quantile(1.0 - p, df)
    low, high = 0.0, 1.0
    while student_t_cdf(high, df) < p:
        high *= 2.0
    for _ in range(200):
        mid = 0.5 * (low + high)
        if student_t_cdf(mid, df) < p:
            low = mid
        else:
            high = mid
        if high - low < 1e-12 * max(1.0, high):
            break
    return 0.5 * (low + high)


@dataclass(frozen=True)
class MeanCI:
    """Sample mean with a two-sided t confidence interval (half-width ``half_width``)."""

    mean: float
    half_width: float
    count: int

    @property
    def low(self) -> float:
        return self.mean - self.half_width

    @property
    def high(self) -> float:
        return self.mean + self.half_width


def t_critical(count: int, confidence: float) -> float:
    """Two-sided critical t value for ``count`` samples (nan for fewer than 2)."""
    if count < 2:
        return math.nan
    return student_t_quantile(0.5 + confidence / 2.0, count - 1)


def mean_ci(samples: np.ndarray, confidence: float = 0.95) -> MeanCI:
    """Mean and t confidence interval of finite samples (nan samples are dropped)."""
    values = np.asarray(samples, dtype=np.float64)
    values = values[np.isfinite(values)]
    count = int(values.size)
    if count == 0:
        return MeanCI(math.nan, math.nan, 0)
    mean = float(values.mean())
    if count < 2:
        return MeanCI(mean, math.nan, count)
    sem = float(values.std(ddof=1)) / math.sqrt(count)
    return MeanCI(mean, t_critical(count, confidence) * sem, count)


@dataclass(frozen=True)
class WelchResult:
    """Welch's unequal-variance t-test of H1: mean(a) < mean(b)."""

    difference: float  # mean(a) - mean(b)
    t_statistic: float
    degrees_of_freedom: float
    p_one_sided: float  # P(T <= t) under H0: equal means


def welch_less(a: np.ndarray, b: np.ndarray) -> WelchResult:
    """One-sided Welch t-test that ``a`` has the lower mean; nan samples are dropped."""
    x = np.asarray(a, dtype=np.float64)
    y = np.asarray(b, dtype=np.float64)
    x = x[np.isfinite(x)]
    y = y[np.isfinite(y)]
    if x.size < 2 or y.size < 2:
        return WelchResult(math.nan, math.nan, math.nan, math.nan)
    difference = float(x.mean() - y.mean())
    vx = float(x.var(ddof=1)) / x.size
    vy = float(y.var(ddof=1)) / y.size
    se2 = vx + vy
    if se2 == 0.0:
        # Both samples constant: the sign of the difference decides with certainty.
        p = 0.0 if difference < 0 else (1.0 if difference > 0 else 0.5)
        return WelchResult(difference, math.copysign(math.inf, difference) if difference else 0.0, math.inf, p)
    t = difference / math.sqrt(se2)
    df = se2 * se2 / (vx * vx / (x.size - 1) + vy * vy / (y.size - 1))
    return WelchResult(difference, t, df, student_t_cdf(t, df))


def trailing_moving_average(values: np.ndarray, window: int) -> np.ndarray:
    """Trailing moving average; the first window-1 points average what is available."""
    series = np.asarray(values, dtype=np.float64)
    cumulative = np.concatenate(([0.0], np.cumsum(series)))
    index = np.arange(1, series.size + 1)
    start = np.maximum(index - window, 0)
    return (cumulative[index] - cumulative[start]) / (index - start)


def convergence_trial(curve: np.ndarray, fraction: float, window: int, final_window: int) -> float:
    """First trial at which the moving-averaged ``curve`` has covered ``fraction`` of its total change.

    The total change runs from the first smoothed value to the mean of the last ``final_window``
    smoothed values (the paper's "~90% convergence point", Fig. 7). Returns nan when the curve does
    not change at all: a flat curve has no convergence point.
    """
    smoothed = trailing_moving_average(curve, window)
    if smoothed.size == 0:
        return math.nan
    start = smoothed[0]
    final = float(smoothed[-final_window:].mean())
    change = final - start
    if abs(change) <= 1e-12 * max(1.0, abs(start), abs(final)):
        return math.nan
    progress = (smoothed - start) / change
    return float(np.argmax(progress >= fraction))


@dataclass(frozen=True)
class PairedResult:
    """Paired t-test of H1: mean(a - b) < 0, over pairs where both values are finite."""

    difference: float  # mean of a - b
    half_width: float  # two-sided CI half-width of that mean
    t_statistic: float
    pairs: int
    p_one_sided: float


def paired_less(a: np.ndarray, b: np.ndarray, confidence: float = 0.95) -> PairedResult:
    """One-sided paired t-test that ``a`` is lower than ``b`` (a[i] and b[i] measured on the same unit)."""
    x = np.asarray(a, dtype=np.float64)
    y = np.asarray(b, dtype=np.float64)
    if x.shape != y.shape:
        raise ValueError(f"paired samples need equal shapes, got {x.shape} and {y.shape}")
    both = np.isfinite(x) & np.isfinite(y)
    differences = x[both] - y[both]
    ci = mean_ci(differences, confidence)
    if differences.size < 2:
        return PairedResult(ci.mean, ci.half_width, math.nan, int(differences.size), math.nan)
    sem = float(differences.std(ddof=1)) / math.sqrt(differences.size)
    if sem == 0.0:
        p = 0.0 if ci.mean < 0 else (1.0 if ci.mean > 0 else 0.5)
        return PairedResult(ci.mean, 0.0, math.copysign(math.inf, ci.mean) if ci.mean else 0.0,
                            int(differences.size), p)
    t = ci.mean / sem
    return PairedResult(ci.mean, ci.half_width, t, int(differences.size), student_t_cdf(t, differences.size - 1))
