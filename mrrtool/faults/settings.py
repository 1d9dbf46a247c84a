"""The fault detector's settings: the estimator's and the residual evaluation's, without the kernels.

:class:`EstimatorSettings` (filter, estimator and adaptive law, Eq. 5.6, 5.14–5.23; the
computation is ``estimator``'s) and :class:`ThresholdSpec` (the residual evaluation, Eq. 5.18–5.20,
5.44, Remark 7; the computation is ``thresholds``'s), kept apart from the compiled kernels so that
building the options and reading settings import no numba. Both are re-exported where they are
computed (``mrrtool.faults.estimator``, ``mrrtool.faults.thresholds``). ``BAD_ROW_ACTIONS`` is the
online detector's one setting of its own (``mrrtool.follow``: what a malformed row does).
"""

from __future__ import annotations

from dataclasses import dataclass, field

from ..errors import InvalidParameter
from ..options import check_fields, option
from ..validate import BETA_MIN, DAY_S, GAIN_MAX, check_finite

ESTIMATORS = ("distributed", "centralized", "nominal", "momentum")
ADAPTATIONS = ("gradient", "normalized", "rls")
THESIS_GAMMA = (3.5, 2.0, 2.25, 3.0)
BAD_ROW_ACTIONS = ("skip", "stop")  # ``mrrtool.follow``: skip a malformed row, or stop (exit 3)


@dataclass(frozen=True)
class EstimatorSettings:
    """Detector front end. Defaults are the thesis's (sec. 5.5): α 1, β 10, σ0 0.1, Γ diag(3.5, 2, 2.25, 3).

    Attributes
    ----------
    estimator : str
        One of ``ESTIMATORS``: ``distributed`` (Eq. 5.21), ``centralized`` (Eq. 5.15, also reads
        the lower joints' q, q̇), ``nominal`` (θ̂ = θ̂(0), no adaptation) or ``momentum`` (the
        generalized-momentum observer, ``estimator`` module docstring).
    alpha : float
        α of the filter f(t) = α e^{−βt}, Eq. (5.6), 1/s.
    beta : float
        β, the filter's pole, 1/s.
    adaptation : str
        ``gradient`` (the plain law, Eq. 5.22), ``normalized`` or ``rls`` (``estimator`` module
        docstring).
    gamma : tuple of 4 float
        diag(Γ): the adaptation gains of B, Fc, Fs, Fτ, Eq. (5.22).
    sigma0 : float
        σ0 of the σ-modification σ_s(‖θ̂‖), Eq. (5.23): 0 inside M0, rising to σ0 at 2 M0.
    m0 : float or None
        M0 of Eq. (5.23); None → ``m0_factor`` · ‖θ_nominal‖ (the thesis: "from the nominal
        parameters"; it must exceed ‖θ‖).
    m0_factor : float
        The factor on ‖θ_nominal‖ when ``m0`` is None.
    normalized_rate : float
        λ_n of the normalized law, 1/s.
    normalized_eps : float
        ε_n of the normalized law (added to Y_f Γ Y_fᵀ).
    rls_memory : float
        Memory of the ``rls`` law, s: forgetting factor λ = 1 − h / rls_memory per sample.
    rls_p0 : float
        Initial covariance of the ``rls`` law, P(0) = rls_p0 · I in relative parameters θ_j/θ_nom,j.
    rls_p_max : float
        Bound on trace P of the ``rls`` law: forgetting stops there.
    hold : str
        Input hold of the filter discretisation, ``foh`` or ``zoh``.
    stick_velocity : float
        |q̇| (rad/s, link side) at or below which the joint is taken as stuck (``friction_sign``);
        0 gives the thesis's plain sign(q̇).
    stick_hold : float
        Bound of the stuck joint's friction "sign": clip((τ_cmd − τ_s/γ) / breakaway, ±stick_hold).
    observer_gain : float
        K_O of the ``momentum`` estimator, 1/s.
    filter_gains : tuple of 2 float
        (α, β) of the filter in use: (K_O, K_O) for ``momentum`` (property).

    Raises
    ------
    InvalidParameter
        An unknown ``estimator`` or ``adaptation``, ``gamma`` not four positive numbers, or a
        setting that is not finite or out of its range.
    """

    estimator: str = field(default="distributed", metadata=option(
        kind="choice", choices=ESTIMATORS,
        help="distributed Eq. (5.21) (own joint only), centralized Eq. (5.15) (δ_f from the lower joints), "
             "nominal (no adaptation), momentum (generalized-momentum observer, De Luca & Mattone 2003: "
             "nominal model, filter K_O/(s + K_O))."))
    alpha: float = field(default=1.0, metadata=option(min=0, max=GAIN_MAX, min_open=True,
                                                       help="Filter gain α of f(t) = α e^{−βt}."))
    beta: float = field(default=10.0, metadata=option(min=BETA_MIN, max=GAIN_MAX, unit="1/s",
                                                       help="Filter pole β (1/s)."))
    adaptation: str = field(default="gradient", metadata=option(
        kind="choice", choices=ADAPTATIONS,
        help="gradient: the thesis's law Eq. (5.22) (slow with these signal sizes); normalized: a normalised gradient; "
             "rls: recursive least squares with forgetting (beyond the thesis; converges where the gradients cannot)."))
    gamma: tuple[float, float, float, float] = field(default=THESIS_GAMMA, metadata=option(
        kind="floats", count=4, min=0, max=GAIN_MAX, min_open=True, help="diag(Γ) for [B, Fc, Fs, Fτ]."))
    sigma0: float = field(default=0.1, metadata=option(min=0, max=GAIN_MAX,
                                                        help="σ0 of the switching σ-modification Eq. (5.23)."))
    m0: float | None = field(default=None, metadata=option(min=0, max=GAIN_MAX, min_open=True,
                                                            help="M0 of Eq. (5.23).", default_text="1.5·‖θ_nominal‖"))
    m0_factor: float = 1.5
    normalized_rate: float = field(default=2.0, metadata=option(
        min=0, max=GAIN_MAX, min_open=True, unit="1/s", flag="rate", help="Rate λ_n (1/s) of the normalized adaptation."))
    normalized_eps: float = 1e-10
    rls_memory: float = field(default=30.0, metadata=option(
        min=0, max=GAIN_MAX, min_open=True, unit="s", help="rls: memory (s) of the forgetting factor λ = 1 − h/memory."))
    rls_p0: float = 1e8
    rls_p_max: float = 1e10
    hold: str = "foh"
    stick_velocity: float = 5e-3
    stick_hold: float = 1.0
    observer_gain: float = field(default=25.0, metadata=option(min=0, max=GAIN_MAX, min_open=True, unit="1/s",
                                                                help="momentum: observer gain K_O (1/s)."))

    def __post_init__(self):
        check_fields(self)
        for name in ("m0_factor", "normalized_eps"):
            check_finite(name, getattr(self, name), min=0, max=GAIN_MAX, min_open=True)
        for name in ("rls_p0", "rls_p_max"):
            check_finite(name, getattr(self, name), min=0, max=1e15, min_open=True)
        for name in ("stick_velocity", "stick_hold"):
            check_finite(name, getattr(self, name), min=0, max=GAIN_MAX)

    @property
    def filter_gains(self) -> tuple[float, float]:
        """(α, β) of the filter f(t) = α e^{−βt}: (K_O, K_O) for the momentum observer."""
        if self.estimator == "momentum":
            return self.observer_gain, self.observer_gain
        return self.alpha, self.beta

    def to_dict(self) -> dict:
        """The settings as JSON-ready values (tuples as lists)."""
        return {k: (list(v) if isinstance(v, tuple) else v) for k, v in self.__dict__.items()}


METHODS = ("bound", "adaptive", "sliding", "fixed", "cusum", "glr")
STATISTICS = ("cusum", "glr")  # methods whose statistic and threshold are unitless
DEFAULT_METHOD = "glr"  # the best in the detector study (docs/design.md, Fault isolation and drift detection)


@dataclass(frozen=True)
class ThresholdSpec:
    """Residual-evaluation settings (the methods: ``thresholds`` module docstring).

    Torques are those of the residual e: motor side, N·m, filtered by f(t) of Eq. (5.6) unless
    named unfiltered. The ``cusum`` settings apply to ``glr`` too, whose step half is the CUSUM.

    Attributes
    ----------
    method : str
        One of ``METHODS``: ``bound``, ``adaptive``, ``sliding``, ``fixed``, ``cusum``, ``glr``.
    value : float or None
        ``fixed``: the constant threshold ρ, N·m (filtered); None for the other methods.
    eps : float
        ε of Eq. (5.44), N·m (filtered): allowance for one-sample discretisation mismatch, added
        to the ``bound``, ``adaptive`` and ``sliding`` levels.
    bound_pct : float
        ``bound``: θ within nominal ± this % (also the share of the filtered stick friction
        added to the level).
    delta_bar : float
        ``bound``: δ̄, allowance for |δ_f| in the distributed case, N·m (filtered).
    window : float
        ``sliding``: W, length of the trailing window, s.
    guard : float
        ``sliding``: G, gap between the window and the present sample, s.
    margin : float
        ``sliding``: factor on the window's maximum of |e|.
    drift : float
        ``cusum``: ν, subtracted per sample, in units of the residual scale.
    h : float
        ``cusum``: decision threshold of max(g⁺, g⁻) (unitless).
    baseline_s : float
        ``cusum``: time constant of the mean/scale tracker of the innovation, s (``glr``: also the
        forgetting of its baseline model).
    min_scale : float
        ``cusum``: floor of the scale of the innovation w, N·m (unfiltered).
    clip : float
        ``cusum``: the normalised innovation is clipped to ±clip (one-sample spikes cannot alarm
        alone).
    warmup : float
        ``cusum``: no decision before this time, s (baseline learning).
    release_s : float
        ``cusum``: while stuck and for this long after breakaway only large deviations count, s.
    release_tau : float
        ``cusum``: baseline time constant during that time, s.
    cusum_guard : float
        ``cusum``: delay of the baseline, s (below ``release_s``).
    stick_allow : float
        ``cusum``: while stuck, torque beyond (1 + this) × the nominal breakaway is a fault.
    glr_h : float
        ``glr``: decision threshold of the slope statistic (unitless).
    glr_window : float
        ``glr``: candidate change times lie within this many seconds before the sample, s.
    glr_stride : float
        ``glr``: spacing of the candidate change times, s.
    glr_warmup : float
        ``glr``: no slope decision before this time, s (the baseline model is learning).
    label : str
        The method as the user writes it, e.g. ``fixed:0.0002`` (property).
    unit : str
        Unit of the statistic and its threshold: ``"N·m"``, or ``""`` for ``cusum`` and ``glr``
        (property).

    Raises
    ------
    InvalidParameter
        An unknown ``method``, ``fixed`` without a positive ``value``, or a setting that is not
        finite or out of its range.
    """

    method: str = DEFAULT_METHOD
    value: float | None = None  # fixed
    eps: float = field(default=5e-5, metadata=option(  # ε of Eq. (5.44): one-sample discretisation mismatch
        min=0, max=GAIN_MAX, unit="N·m", help="ε allowance added to dead zones (N·m, filtered)."))
    bound_pct: float = field(default=50.0, metadata=option(min=0, max=100, unit="%",
                                                            help="bound: θ within nominal ± PCT %."))
    delta_bar: float = 0.0  # bound: |δ_f| allowance in the distributed case
    window: float = field(default=10.0, metadata=option(min=0, max=DAY_S, min_open=True, unit="s",
                                                         help="sliding: window W (s)."))
    guard: float = 0.2  # sliding: G, s (cusum has its own cusum_guard)
    margin: float = field(default=1.5, metadata=option(min=0, max=GAIN_MAX,
                                                        help="sliding: factor on the window maximum."))
    drift: float = field(default=2.0, metadata=option(min=0, max=GAIN_MAX,
                                                       help="cusum: drift ν (residual scales)."))
    h: float = field(default=20.0, metadata=option(min=0, max=GAIN_MAX, min_open=True, flag="cusum-h",
                                                    help="cusum, glr: decision threshold h of the CUSUM (unitless)."))
    baseline_s: float = 2.0  # cusum: time constant of the mean/scale tracker, s
    min_scale: float = 1e-4  # cusum: floor of the scale of w (N·m, unfiltered)
    clip: float = 10.0  # cusum: |n| clipped here (one-sample spikes cannot alarm alone)
    warmup: float = 2.0  # cusum: no decision before this time, s (baseline learning)
    release_s: float = 0.15  # cusum: no decision while stuck and this long after breakaway, s
    release_tau: float = 0.02  # cusum: baseline time constant during that time, s
    cusum_guard: float = 0.05  # cusum: delay of the baseline, s (must be < release_s)
    stick_allow: float = 0.5  # cusum: while stuck, torque beyond (1 + this) × nominal breakaway is a fault
    glr_h: float = field(default=55.0, metadata=option(  # 1.25 × the fault-free maximum, docs/design.md
        min=0, max=GAIN_MAX, min_open=True,
        help="glr: decision threshold of the slope GLR (a log-likelihood ratio, unitless)."))
    glr_window: float = 1.0  # glr: candidate change times within this many seconds, s
    glr_stride: float = 0.005  # glr: spacing of the candidate change times, s
    glr_warmup: float = 5.0  # glr: no slope decision before this time, s (the baseline model is learning)

    def __post_init__(self):
        if self.method not in METHODS:
            raise InvalidParameter("method", "must be one of bound, adaptive, sliding, fixed:VALUE, cusum, glr; "
                                   f"got {self.method!r}")
        if self.method == "fixed" and (self.value is None or not self.value > 0):  # inf: never alarms
            raise InvalidParameter("value", f"fixed:VALUE needs a positive VALUE (N·m), got {self.value!r}")
        check_fields(self)
        check_finite("glr_window", self.glr_window, min=0, max=60.0, min_open=True)
        check_finite("glr_stride", self.glr_stride, min=0, max=self.glr_window, min_open=True)
        for name in ("delta_bar", "stick_allow"):
            check_finite(name, getattr(self, name), min=0, max=GAIN_MAX)
        for name in ("guard", "warmup", "release_s", "cusum_guard", "glr_warmup"):
            check_finite(name, getattr(self, name), min=0, max=DAY_S)
        for name in ("baseline_s", "release_tau", "min_scale", "clip"):
            check_finite(name, getattr(self, name), min=0, max=DAY_S, min_open=True)

    @property
    def label(self) -> str:
        """The method as the user writes it (``fixed:2e-4``)."""
        return f"fixed:{self.value:g}" if self.method == "fixed" else self.method

    @property
    def unit(self) -> str:
        """Unit of the statistic and its threshold.

        N·m (filtered torque), or "" for the unitless statistics of ``cusum`` and ``glr``.
        """
        return "" if self.method in STATISTICS else "N·m"

    def to_dict(self) -> dict:
        """The settings as JSON-ready values."""
        return dict(self.__dict__)


def parse_threshold(method: str, **overrides) -> ThresholdSpec:
    """``bound|adaptive|sliding|cusum|glr|fixed:VALUE`` → ThresholdSpec (``overrides``: other fields).

    Parameters
    ----------
    method : str
        A method name, or ``fixed:VALUE`` with VALUE the threshold in N·m (filtered).
    **overrides
        Other :class:`ThresholdSpec` fields (``window=5.0``...).

    Returns
    -------
    ThresholdSpec
        The validated settings.

    Raises
    ------
    InvalidParameter
        An unknown method (parameter ``method``), a ``fixed`` VALUE that is not a finite number
        > 0 (parameter ``value``), or an override out of range.
    """
    method = method.strip()
    if method.startswith("fixed"):
        _, _, val = method.partition(":")
        try:
            value = check_finite("value", val, min=0, max=GAIN_MAX, min_open=True)
        except InvalidParameter:
            raise InvalidParameter("value", f"{method}: expected fixed:VALUE with VALUE a finite number > 0 "
                                   f"and <= {GAIN_MAX:g} (N·m), e.g. fixed:2e-4") from None
        return ThresholdSpec(method="fixed", value=value, **overrides)
    return ThresholdSpec(method=method, **overrides)
