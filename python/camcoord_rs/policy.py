"""Observation policies: what each planning cycle asks the MILP to do.

``paper`` is the paper's formulation: weights (41), each object paid once per cycle, looks
allowed up to the edge of the view. ``improved`` changes only what the planner asks for:

* **weights for what gets executed** — a look at step k pays for the uncertainty it removes,
  λ_max(P[k]) (see *even weights*); only steps 1..e are ever executed (the plan is replaced after
  e steps), so later steps pay ``late_weight`` of that: enough to leave the cameras well placed
  for the next cycle;
* **a margin inside the view** — each planned look keeps the object ``margin_sigmas`` predicted
  angular standard deviations inside the field of view (at least ``min_margin_fraction``, at
  most ``max_margin_fraction`` of the half view), so that prediction errors of a few
  thousandths of a radian do not turn it into a miss. Two since session 11: the look search's
  plans make their looks as close to the views' edges as the margins let them (its look sets are
  taut), so the margin is what decides whether a look hits (at 10 objects, 8 seeds: 6 tracked
  with two, 3 with one; docs/tracking-history.md, "Looks on the edge (session 11)");
* **several looks per cycle** — each object may pay off at up to ``max_looks`` steps, its r-th
  look earning ``look_decay``^(r−1) of its best weight (a diminishing reward: a second look
  mostly refines the velocity; 1 pays every look in full);
* **urgency** — a look at step k is weighed by λ_max ``lookahead`` steps later, the
  uncertainty the object reaches if this look is not made: an object whose velocity is poorly
  known is looked at while it is still easy to find, not once it is lost;
* **even weights** — ``weight_curve = "log"`` weighs a look by log(1 + λ_max / ``weight_scale``)
  instead of λ_max, and at most ``weight_cap``: an object already lost (λ_max in the thousands)
  must not make the planner give up every other object to look for it, yet the longer an object
  waits, the more a look at it is worth;
* **looks that will hit** — a look at an object whose predicted angles are too uncertain for the
  view mostly misses (measured: half the looks at objects whose angular standard deviation is
  half the half view or more, none beyond the whole half view); with ``hit_power`` γ > 0 the
  weight of an object's look is multiplied by P^γ, P the probability that a look centred on its
  predicted mean from the best-placed camera has it in view (Gaussian angles, per axis), so the
  cameras spend their time on looks that pay;
* **re-acquisition** — an object whose predicted angular uncertainty exceeds
  ``search_threshold`` of the half view is lost for a look at its mean. It is looked for over its
  uncertainty region instead: besides the mean, six *search points* at ±``search_spread``
  standard deviations along the principal axes of its position covariance become targets of
  their own, each paying its share of the object's weight (the Gaussian mass it stands for), so
  the plan sweeps the cameras across the region. At most ``max_searched`` objects (the most
  uncertain) are searched per cycle — two by default since session 10: with the look search on
  reachable sets (``plan``'s ``reach``) the planner reaches these points far more often than the
  greedy did, and searching for four objects a cycle loses more of the others (docs/tracking-history.md,
  "The look search on reachable sets (session 10)").
  With ``search_belief = "particles"`` (the default since session 16) the mean and the six points
  of a searched object are instead the seven cluster means of a particle belief of where it can
  be (:mod:`camcoord_rs.belief`, kept by the controller), which drops the places the cameras
  have looked at without finding it: the filter's Gaussian does not, so its search points stay
  where the cameras already looked in vain. Split seven ways, each target weighs less than a look
  at a tracked object, and the plans put the search off while the cloud spreads. So
  ``search_boost`` (3 by default, since session 26) multiplies them all, in the cycles that search
  a single object only (``search_boost_guard = "alone"``): boosting every searched object lowered
  the tracking metric at 20 objects about sixfold but started cascades on a few seeds, where the
  cameras chased two lost objects and lost a third; with the guard the metric falls nearly as far
  (median 347–417 → 37 over 48 seeds) and the object-steps stay where they were, at 20 and at 40
  objects (docs/tracking-history.md, "A guarded search boost"). With ``search_share = "top"`` the
  likeliest target pays the whole weight (the others in proportion); ``search_boost_max_lambda``
  limits both to objects whose λ_max is at most that (both off);
* **young objects** — an object no measurement has corrected since it was detected (a spawn, known
  only from where it appeared) weighs ``unobserved_boost`` times more: it is cheap to find while
  young and expensive once lost, which one cycle's weights do not see (at 20 objects most such
  objects were never looked at until lost). Off by default: 3 changed nothing measurable (20
  objects, 8 seeds: 92.2 % of object-steps tracked against 93.3 %; docs/tracking-history.md, "Looks on
  the edge (session 11)");
* **near objects** — an object whose distance d from the cameras is below ``near_distance``
  weighs as if its λ_max were (``near_distance`` / d)² times larger: its position variance seen as
  an angle, the quantity that decides whether a look at it hits. Tracking counts λ_max alone, but
  the angles of an object close to a camera, or close to its vertical axis, grow uncertain fastest,
  so it must be seen sooner to be found at all. ``near_measure`` says which distance:
  ``"horizontal"`` (default) the largest horizontal distance from a camera — an azimuth error is
  the position error over it (SPEC §4's box test takes the azimuth, ill-conditioned under and
  above a camera), and the camera that has the largest sees the object best — or ``"distance"``
  the distance to the nearest camera (session 12's, with 100 m: within 40 m of a camera tracked
  objects were lost 6–9 times per 1000 object-steps without it, 1.9–2.5 with it). With the
  horizontal distance and 50 m, at 20 objects (four 8-seed runs against six): 95.7 % of
  object-steps tracked against 94.0 % with the distance and 100 m, and loss onsets within 0.5 rad
  of a camera's vertical 1.0–1.1 per 1000 against 1.8–2.1 (docs/tracking-history.md, "Misses at the
  poles");
* **earlier looks pay more** — step k of p also weighs 1 − ``weight_decay`` · k / (p − 1) (0.9 by
  default, like the paper's (p + 1 − k) factor): the look search otherwise puts looks anywhere in
  the horizon, and those after the executed steps are never made;
* **azimuth sweeps** — under a camera looking down, the azimuth of an object near its nadir is
  far less certain than its elevation (σ / r, r the horizontal distance), and a look at its mean
  misses it sideways (measured: a third of such looks within 5 m horizontally). An object whose
  azimuth standard deviation from some camera exceeds ``sweep_threshold`` of the half view (and
  that is not searched) also gets ``sweep_points`` targets on either side of its mean, its
  predicted positions turned about that camera's vertical axis by multiples of ``sweep_step``
  radians, sharing its weight by the Gaussian mass in azimuth they stand for: a camera that
  sweeps across the arc in consecutive steps (views overlapping when ``sweep_step`` is under the
  full view) earns the object's whole weight, and covers several times the azimuth a single
  look does. From every other camera the points lie within a fraction of a view of the mean;
* **replanning often** — the improved mode executes ``execute`` steps of each plan (5; the paper
  15) and then plans again from the updated filters, each cycle within its own e·Δt (0.1 s in
  real time): the same computing time per second, spent on plans that know about the last
  sightings and misses three times sooner (an object found stops being searched for within 5
  steps, not 15; a look planned from a stale forecast is redone from a fresh one). At 20 objects (16 seeds,
  four runs against five) 96.4 % of the object-steps tracked against 95.5 % and all 20 at 54 % of
  the steps against 49 % (12 of the 16 seeds up); at 40 objects (8 seeds) 82.7 % against 80.4 %;
  e = 3 and e = 10 gave nothing measurable (one run each; docs/tracking-history.md, "Replanning every 5
  steps");
* **a tour across cycles** — one cycle sees 30 steps, so an object that falls due after them
  (its forecast λ_max passes ``tour_due``) but that only a camera leaving now reaches in time is
  invisible to it. With ``tour_boost`` > 1, before every cycle the cameras' next ``tour_steps``
  steps are scheduled as one tour (:func:`tour_arrivals`: the objects not searched, in the order
  they fall due, each by the camera there first, with fly-by slews timed on the rate and
  acceleration limits, then improved by moving one object at a time to where it lowers the
  summed lateness most), and the objects it reaches within the plan's horizon with at most
  ``tour_slack`` steps to spare before they fall due weigh ``tour_boost`` times more in this
  cycle's plan; the one-cycle search still places every look. On by default since session 39
  (``tour_boost`` 2, ``tour_slack`` 10): at 20 objects, work-bounded, all 20 stay tracked at 2.4
  more points of the steps over 400 seeds (se 1.05; on the 200 seeds 200–399, new in session 39,
  +3.2, se 1.5), 74 of the 400 seeds tracked against 49, with 9 fewer sightings a run; with the
  truth it gains 3.0 points (se 0.7, 48 seeds). Docs/tracking-history.md, "The tour in the
  package (session 39)".

Modes change only the planner; the simulated world is the same in every mode.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from . import _core
from ._numpy import tour as _np_tour
from ._validate import backend_name, finite_array, nonnegative_scalar, positive_int, positive_scalar
from .belief import DEFAULT_START as DEFAULT_BELIEF_START
from .geometry import local_angles
from .rig import CameraRig, CameraState
from .tracking import paper_weights

MODES = ("paper", "improved")
WEIGHT_CURVES = ("linear", "log")
NEAR_MEASURES = ("horizontal", "distance")
SEARCH_BELIEFS = ("particles", "gaussian")
SEARCH_SHARES = ("mass", "top")
#: Which searched objects :func:`searched_weights` weighs up (``search_boost_guard``).
SEARCH_BOOST_GUARDS = ("none", "likeliest", "alone")
#: Search points per searched object: ± along each of its position covariance's three axes.
SEARCH_POINTS = 6


@dataclass(frozen=True)
class ImprovedPolicy:
    """Parameters of the ``improved`` mode (the module docstring says what each does; the
    defaults were chosen by closed-loop measurements: docs/tracking.md, "Where the planner stands at
    20 objects", and the sessions in docs/tracking-history.md).

    Attributes
    ----------
    late_weight : float in (0, 1]
        Weight of looks after the executed steps, relative to the executed ones.
    margin_sigmas : float >= 0
        Planned looks keep the object this many predicted angular std devs inside the view ...
    max_margin_fraction, min_margin_fraction : float in [0, 1)
        ... at most / at least this fraction of the half view (per axis).
    max_looks : int >= 1
        Steps each object may pay off per cycle, the right-hand side of (40).
    look_decay : float in [0, 1]
        The r-th of those looks earns look_decay^(r−1) of the object's best weight.
    weight_cap : float > 0
        Largest weight of a look (inf: no cap).
    weight_curve : {"log", "linear"}; weight_scale : float > 0
        A look weighs log(1 + λ_max / weight_scale), or λ_max.
    weight_decay : float in [0, 1)
        Step k of p also weighs 1 − weight_decay · k / (p − 1).
    lookahead : int >= 0
        Steps ahead at which λ_max is taken for the weight of a look.
    search_spread : float >= 0 (std devs; 0 = no search); search_threshold : float > 0
        Lost objects (angular std dev above search_threshold of the half view) get search points
        at ± search_spread std devs along the principal axes of their position covariance ...
    max_searched : int >= 0
        ... for at most this many objects per cycle, the most uncertain first.
    search_belief : {"particles", "gaussian"}
        Where a searched object's mean and search points go: ``"particles"`` the clusters of
        its particle belief, which knows where the cameras looked and did not find it
        (:mod:`camcoord_rs.belief`; kept by :class:`~camcoord_rs.horizon.RecedingHorizon`),
        ``"gaussian"`` its filter's covariance axes only.
    search_share : {"mass", "top"}; search_boost : float > 0; search_boost_max_lambda : float > 0
        What a searched object's targets pay: ``"mass"`` each its share of the object's weight
        (the Gaussian or cluster mass it stands for), ``"top"`` its share over the largest share
        among them (the likeliest target pays the whole weight); times search_boost (1 = off).
        Both only while the object's λ_max is now at most search_boost_max_lambda (inf: always);
        past it, ``"mass"`` and no boost (:func:`searched_weights`).
    search_boost_guard : {"none", "likeliest", "alone"}
        Which searched objects get that: ``"none"`` every one, ``"likeliest"`` only the one with
        the smallest λ_max now (the most compact belief), ``"alone"`` only in cycles that search
        a single object: guards against the cascade where chasing two lost objects loses a third.
    belief_particles : int >= 10; belief_start : float > 0 (length²); belief_miss_weight : float in [0, 1)
        Particles per cloud; the λ_max above which an unseen object gets one; the factor on a
        particle's weight for every step it was in a camera's view while the object was not seen.
    hit_power : float >= 0
        Looks at an object not searched weigh P^hit_power more, P the chance that a look at its
        predicted mean sees it (:func:`hit_probability`); 0 = off.
    sweep_step : float >= 0 (rad; 0 = no sweeps); sweep_points : int >= 1
        Objects not searched whose azimuth std dev from some camera exceeds sweep_threshold of
        the half view get sweep_points targets on either side, turned by multiples of
        sweep_step about that camera's vertical axis (:func:`sweep_targets`) ...
    sweep_threshold : float > 0
        ... (fraction of the half view).
    unobserved_boost : float > 0
        Weight factor of objects not yet measured since detection (``KalmanBank.unobserved``);
        1 = off.
    near_distance : float >= 0 (world units; 0 = off)
        Objects nearer than this weigh as if λ_max were (near_distance / distance)² times larger
        (:func:`near_factor`) ...
    near_measure : {"horizontal", "distance"}
        ... the distance: the largest horizontal one from a camera, or the one to the nearest
        camera.
    execute : int >= 1
        Steps executed per planning cycle in the improved mode (SPEC §7's e, the paper's 15 stays
        the paper mode's ``run.execute``); in real time each cycle's budget is execute · Δt.
    tour_boost : float > 0
        Weight factor of the objects a tour of the cameras across cycles reaches within the plan's
        horizon (:func:`tour_boosted`); 1 = off (no tour is planned; the planner of sessions 32–38) ...
    tour_slack : float >= 0 (steps)
        ... with at most this many steps to spare before they fall due (inf: every one) ...
    tour_steps : int >= 1
        ... the tour covering this many steps ...
    tour_due : float > 0 (length²)
        ... an object falling due when its forecast λ_max passes this.
    """

    late_weight: float = 0.6
    margin_sigmas: float = 2.0
    max_margin_fraction: float = 0.6
    min_margin_fraction: float = 0.0
    max_looks: int = 1
    look_decay: float = 1.0
    weight_cap: float = np.inf
    weight_curve: str = "log"
    weight_scale: float = 0.1
    weight_decay: float = 0.9
    lookahead: int = 0
    search_spread: float = 1.5
    search_threshold: float = 0.5
    max_searched: int = 2
    search_belief: str = "particles"
    search_share: str = "mass"
    search_boost: float = 3.0
    search_boost_max_lambda: float = np.inf
    search_boost_guard: str = "alone"
    belief_particles: int = 1000
    belief_start: float = DEFAULT_BELIEF_START
    belief_miss_weight: float = 1e-3
    hit_power: float = 0.0
    sweep_step: float = 0.15
    sweep_points: int = 2
    sweep_threshold: float = 0.5
    unobserved_boost: float = 1.0
    near_distance: float = 50.0
    near_measure: str = "horizontal"
    execute: int = 5
    tour_boost: float = 2.0
    tour_slack: float = 10.0
    tour_steps: int = 100
    tour_due: float = 10.0

    def __post_init__(self):
        if not 0 < self.late_weight <= 1:
            raise ValueError(f"late_weight: must lie in (0, 1], got {self.late_weight}")
        if self.margin_sigmas < 0:
            raise ValueError(f"margin_sigmas: must be >= 0, got {self.margin_sigmas}")
        if not 0 <= self.max_margin_fraction < 1:
            raise ValueError(f"max_margin_fraction: must lie in [0, 1), got {self.max_margin_fraction}")
        if not 0 <= self.min_margin_fraction <= self.max_margin_fraction:
            raise ValueError(f"min_margin_fraction: must lie in [0, max_margin_fraction = {self.max_margin_fraction}], "
                             f"got {self.min_margin_fraction}")
        if self.max_looks < 1:
            raise ValueError(f"max_looks: must be >= 1, got {self.max_looks}")
        if not 0 <= self.look_decay <= 1:
            raise ValueError(f"look_decay: must lie in [0, 1], got {self.look_decay}")
        if not self.weight_cap > 0:
            raise ValueError(f"weight_cap: must be > 0 (inf for none), got {self.weight_cap}")
        if self.weight_curve not in WEIGHT_CURVES:
            raise ValueError(f"weight_curve: must be one of {WEIGHT_CURVES}, got {self.weight_curve!r}")
        if not (np.isfinite(self.weight_scale) and self.weight_scale > 0):
            raise ValueError(f"weight_scale: must be finite and > 0, got {self.weight_scale}")
        if not 0 <= self.weight_decay < 1:
            raise ValueError(f"weight_decay: must lie in [0, 1), got {self.weight_decay}")
        if self.lookahead < 0:
            raise ValueError(f"lookahead: must be >= 0, got {self.lookahead}")
        nonnegative_scalar("search_spread", self.search_spread, "no search")
        if not self.search_threshold > 0:
            raise ValueError(f"search_threshold: must be > 0, got {self.search_threshold}")
        if self.max_searched < 0:
            raise ValueError(f"max_searched: must be >= 0, got {self.max_searched}")
        if self.search_belief not in SEARCH_BELIEFS:
            raise ValueError(f"search_belief: must be one of {SEARCH_BELIEFS}, got {self.search_belief!r}")
        if self.search_share not in SEARCH_SHARES:
            raise ValueError(f"search_share: must be one of {SEARCH_SHARES}, got {self.search_share!r}")
        if not (np.isfinite(self.search_boost) and self.search_boost > 0):
            raise ValueError(f"search_boost: must be finite and > 0 (1 for off), got {self.search_boost}")
        if not self.search_boost_max_lambda > 0:
            raise ValueError(f"search_boost_max_lambda: must be > 0 (inf: always), got {self.search_boost_max_lambda}")
        if self.search_boost_guard not in SEARCH_BOOST_GUARDS:
            raise ValueError(f"search_boost_guard: must be one of {SEARCH_BOOST_GUARDS}, "
                             f"got {self.search_boost_guard!r}")
        positive_int("belief_particles", self.belief_particles, minimum=10)
        positive_scalar("belief_start", self.belief_start)
        if not 0 <= self.belief_miss_weight < 1:
            raise ValueError(f"belief_miss_weight: must lie in [0, 1), got {self.belief_miss_weight}")
        nonnegative_scalar("hit_power", self.hit_power, "off")
        nonnegative_scalar("sweep_step", self.sweep_step, "no sweeps")
        if self.sweep_points < 1:
            raise ValueError(f"sweep_points: must be >= 1, got {self.sweep_points}")
        if not (np.isfinite(self.sweep_threshold) and self.sweep_threshold > 0):
            raise ValueError(f"sweep_threshold: must be finite and > 0, got {self.sweep_threshold}")
        if not (np.isfinite(self.unobserved_boost) and self.unobserved_boost > 0):
            raise ValueError(f"unobserved_boost: must be finite and > 0 (1 for off), got {self.unobserved_boost}")
        nonnegative_scalar("near_distance", self.near_distance, "off")
        if self.near_measure not in NEAR_MEASURES:
            raise ValueError(f"near_measure: must be one of {NEAR_MEASURES}, got {self.near_measure!r}")
        positive_int("execute", self.execute)
        if not (np.isfinite(self.tour_boost) and self.tour_boost > 0):
            raise ValueError(f"tour_boost: must be finite and > 0 (1 for off), got {self.tour_boost}")
        if not self.tour_slack >= 0:
            raise ValueError(f"tour_slack: must be >= 0 (inf: every object the tour reaches), got {self.tour_slack}")
        positive_int("tour_steps", self.tour_steps)
        positive_scalar("tour_due", self.tour_due)


def executed_weights(lam: np.ndarray, execute: int, late_weight: float, cap: float = np.inf,
                     curve: str = "linear", scale: float = 1.0, decay: float = 0.0) -> np.ndarray:
    """(n, p) weights from λ_max of the predicted position covariance at each step: ``"linear"``
    λ_max, or ``"log"`` log(1 + λ_max / scale) (every further growth still counts, but a lost
    object weighs only a few times a tracked one); at most ``cap``; steps after ``execute``
    scaled by ``late_weight``; with ``decay`` d, step k of p also by 1 − d·k/(p − 1), so that of two
    looks at an object the earlier pays more (as the paper's (p + 1 − k) factor does)."""
    lam = np.asarray(lam, dtype=np.float64)
    if curve == "log":
        w = np.log1p(np.maximum(lam, 0.0) / scale)
    elif curve == "linear":
        w = lam.copy()
    else:
        raise ValueError(f"curve: must be one of {WEIGHT_CURVES}, got {curve!r}")
    w = np.minimum(w, cap)
    if decay and w.shape[1] > 1:
        w = w * (1.0 - decay * np.arange(w.shape[1]) / (w.shape[1] - 1))
    w[:, execute + 1:] *= late_weight
    return np.maximum(w, 1e-12)


def _from_cameras(rig: CameraRig, positions: np.ndarray, camera_positions=None) -> np.ndarray:
    """(m, n, p, 3) each object's predicted position relative to each camera."""
    cams = rig.camera_positions(positions.shape[1], camera_positions)
    return positions[None, :, :, :] - cams[:, None, :, :]


def angular_sigma(rig: CameraRig, positions: np.ndarray, lam: np.ndarray, camera_positions=None) -> np.ndarray:
    """(m, n, p, 2) predicted angular standard deviations (rad) of each object seen from each
    camera, (elevation, azimuth).

    A position error of standard deviation σ = √λ_max moves the elevation by about σ / l
    (l the distance) but the azimuth by σ / r, r the horizontal distance: under a camera
    looking down the azimuth of a nearby object is very uncertain.
    """
    positions = finite_array("positions", positions, (None, None, 3))
    lam = finite_array("lam", lam, positions.shape[:2])
    delta = _from_cameras(rig, positions, camera_positions)
    dist = np.linalg.norm(delta, axis=-1)
    horizontal = np.hypot(delta[..., 0], delta[..., 2])
    return np.sqrt(np.maximum(lam, 0.0))[None, :, :, None] / np.maximum(np.stack([dist, horizontal], -1), 1e-9)


def angular_margin(rig: CameraRig, positions: np.ndarray, lam: np.ndarray, sigmas: float, max_fraction: float,
                   camera_positions=None, min_fraction: float = 0.0) -> np.ndarray:
    """(m, n, p, 2) margins: ``sigmas`` times the predicted angular standard deviation seen
    from each camera (:func:`angular_sigma`), per axis, at least ``min_fraction`` and at most
    ``max_fraction`` of that axis's half view."""
    half = 0.5 * rig.fov[:, None, None, :]
    return np.clip(sigmas * angular_sigma(rig, positions, lam, camera_positions), min_fraction * half, max_fraction * half)


def _erf(x: np.ndarray) -> np.ndarray:
    """The error function, to 1.5e-7 (Abramowitz & Stegun 7.1.26); NumPy has none, and this
    one number does not justify a SciPy dependency."""
    x = np.asarray(x, dtype=np.float64)
    t = 1.0 / (1.0 + 0.3275911 * np.abs(x))
    poly = t * (0.254829592 + t * (-0.284496736 + t * (1.421413741 + t * (-1.453152027 + t * 1.061405429))))
    return np.sign(x) * (1.0 - poly * np.exp(-x * x))


def hit_probability(rig: CameraRig, positions: np.ndarray, lam: np.ndarray, camera_positions=None) -> np.ndarray:
    """(n, p) probability that a look centred on an object's predicted mean, by the camera for
    which it is highest, has the object in view: per axis P(|e| <= ν/2) for a Gaussian angular
    error e of :func:`angular_sigma`'s deviation, the two axes independent."""
    sigma = angular_sigma(rig, positions, lam, camera_positions)
    half = 0.5 * rig.fov[:, None, None, :]
    per_axis = _erf(half / (np.sqrt(2.0) * np.maximum(sigma, 1e-300)))
    return np.prod(per_axis, axis=-1).max(axis=0, initial=0.0)


def near_factor(rig: CameraRig, positions: np.ndarray, near_distance: float, camera_positions=None,
                measure: str = "horizontal") -> np.ndarray:
    """(n, p) factor max(1, (near_distance / d)²): λ_max times this factor is the object's position
    variance seen as an angle, scaled to ``near_distance``, for objects nearer than that.

    ``measure`` ``"horizontal"`` (as ``ImprovedPolicy``'s default): d is the largest horizontal
    distance from a camera (an azimuth error is the position error over the horizontal distance,
    and the camera that has the largest sees the azimuth best); ``"distance"``: d is the distance
    from each object's predicted position to the nearest camera (an elevation error is the
    position error over it).
    """
    positions = finite_array("positions", positions, (None, None, 3))
    near_distance = nonnegative_scalar("near_distance", near_distance, "off")
    delta = _from_cameras(rig, positions, camera_positions)
    if measure == "distance":
        dist = np.linalg.norm(delta, axis=-1).min(axis=0)
    elif measure == "horizontal":
        dist = np.hypot(delta[..., 0], delta[..., 2]).max(axis=0)
    else:
        raise ValueError(f"measure: must be one of {NEAR_MEASURES}, got {measure!r}")
    return np.maximum(1.0, (near_distance / np.maximum(dist, 1e-9)) ** 2)


@dataclass(frozen=True)
class SearchTargets:
    """Targets of one cycle: the n objects' predicted means, then six search points for each
    searched (lost) object, then 2S sweep points for each swept object (:func:`sweep_targets`).

    Attributes
    ----------
    positions : (T, p, 3) array, T = n + 6L + 2S·W
        Target positions over the planning steps (world units).
    objects : (T,) int array
        The object each target belongs to (the first n are the objects themselves).
    share : (T,) float array
        Fraction of the object's weight each target pays: 1 for an object neither searched nor
        swept, the Gaussian mass each point stands for (summing to 1 over an object) otherwise.
    searched : (L,) int array
        The searched objects.
    swept : (W,) int array
        The swept objects (none searched).
    """

    positions: np.ndarray
    objects: np.ndarray
    share: np.ndarray
    searched: np.ndarray
    swept: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))

    def not_searched(self, n: int) -> np.ndarray:
        """(n,) bool: the objects this cycle does not search. (A mask rather than np.setdiff1d,
        which imports numpy.ma on its first call: 20 ms of the first real-time cycle.)"""
        n = positive_int("n", n, minimum=0)
        if self.searched.size and self.searched.max() >= n:
            raise ValueError(f"n: the targets search object {self.searched.max()}, so n must exceed it, got {n}")
        mask = np.ones(n, dtype=bool)
        mask[self.searched] = False
        return mask

    @classmethod
    def plain(cls, positions: np.ndarray) -> "SearchTargets":
        """The objects themselves and nothing searched."""
        n = positions.shape[0]
        return cls(positions, np.arange(n), np.ones(n), np.zeros(0, dtype=np.int64))


def _middle_executed_step(execute: int, p: int) -> int:
    """The step at which search and sweeps judge an object's uncertainty: the middle executed one."""
    return min(max(execute // 2, 0), p - 1)


def _lost_sigma(rig: CameraRig, positions: np.ndarray, lam: np.ndarray, execute: int, camera_positions=None):
    """(n,) the angular standard deviation (rad) by which :func:`search_targets` judges an object
    lost: √λ_max over its distance to the nearest camera, at the middle executed step."""
    p = positions.shape[1]
    ref = _middle_executed_step(execute, p)
    cams = rig.camera_positions(p, camera_positions)
    dist = np.linalg.norm(positions[None, :, ref, :] - cams[:, None, ref, :], axis=-1).min(axis=0)
    return np.sqrt(np.maximum(lam[:, ref], 0.0)) / np.maximum(dist, 1e-9)


def search_targets(rig: CameraRig, positions: np.ndarray, pos_cov: np.ndarray, lam: np.ndarray, execute: int,
                   spread: float, threshold: float, max_searched: int, camera_positions=None) -> SearchTargets:
    """Search points covering the uncertainty regions of the objects a look at the mean would miss.

    An object is searched when √λ_max / distance to the nearest camera, at the middle executed
    step, exceeds ``threshold`` of the smallest half view; the ``max_searched`` most uncertain
    such objects are. Their points sit at ±``spread`` standard deviations along the principal
    axes of the position covariance (axes fixed at the middle executed step, so the points move
    smoothly; extent per step from that step's covariance). ``spread`` 0 or ``max_searched`` 0
    turns the search off.
    """
    spread = nonnegative_scalar("spread", spread, "no search")
    threshold = positive_scalar("threshold", threshold)
    max_searched = positive_int("max_searched", max_searched, minimum=0)
    positions = finite_array("positions", positions, (None, None, 3))
    n, p = positions.shape[:2]
    lam = finite_array("lam", lam, (n, p))
    pos_cov = finite_array("pos_cov", pos_cov, (n, p, 3, 3))
    if n == 0 or spread == 0 or max_searched == 0:
        return SearchTargets.plain(positions)
    ref = _middle_executed_step(execute, p)
    sigma = _lost_sigma(rig, positions, lam, execute, camera_positions)
    lost = np.flatnonzero(sigma > threshold * 0.5 * rig.fov.min())
    searched = lost[np.argsort(-lam[lost, ref], kind="stable")][:max_searched]
    if searched.size == 0:
        return SearchTargets.plain(positions)
    _, axes = np.linalg.eigh(pos_cov[searched, ref])  # (L, 3, 3), eigenvectors in columns
    extent = np.sqrt(np.maximum(np.einsum("lia,lkij,lja->lka", axes, pos_cov[searched], axes), 0.0))  # (L, p, 3)
    offsets = spread * extent[:, :, :, None] * np.transpose(axes, (0, 2, 1))[:, None, :, :]  # (L, p, axis, xyz)
    points = positions[searched][:, :, None, :] + np.concatenate([offsets, -offsets], axis=2)  # (L, p, 6, 3)
    points = np.transpose(points, (0, 2, 1, 3)).reshape(-1, p, 3)
    # The mean and each point stand for the Gaussian mass around them (density ratio e^{-s²/2}).
    q = np.exp(-0.5 * spread * spread)
    share = np.ones(n)
    share[searched] = 1.0 / (1.0 + SEARCH_POINTS * q)
    return SearchTargets(
        positions=np.concatenate([positions, points], axis=0),
        objects=np.concatenate([np.arange(n), np.repeat(searched, SEARCH_POINTS)]),
        share=np.concatenate([share, np.full(SEARCH_POINTS * searched.size, q / (1.0 + SEARCH_POINTS * q))]),
        searched=searched,
    )


def belief_search_targets(targets: SearchTargets, beliefs) -> SearchTargets:
    """``targets`` (from :func:`search_targets`, no sweep points yet) with every searched object
    that has a particle cloud in ``beliefs`` (:class:`~camcoord_rs.belief.LostBeliefs`) searched
    on it: its mean and six search points become the cloud's seven cluster means moved over the
    horizon, each paying its cluster's share of the object's weight."""
    if targets.swept.size:
        raise ValueError("targets: must not have sweep points yet (add them after the belief's search)")
    n, p = beliefs.n, targets.positions.shape[1]
    if targets.positions.shape[0] != n + SEARCH_POINTS * targets.searched.size:
        raise ValueError(f"targets: expected {n} objects and {SEARCH_POINTS} points per searched object, got "
                         f"{targets.positions.shape[0]} targets")
    if beliefs.clusters != 1 + SEARCH_POINTS:
        raise ValueError(f"beliefs: {1 + SEARCH_POINTS} clusters replace the mean and {SEARCH_POINTS} points, "
                         f"got {beliefs.clusters}")
    positions, share = targets.positions.copy(), targets.share.copy()
    for slot, j in enumerate(targets.searched):  # at most max_searched objects
        if not beliefs.active[j]:
            continue
        rows = np.concatenate([[j], n + SEARCH_POINTS * slot + np.arange(SEARCH_POINTS)])
        positions[rows], share[rows] = beliefs.search_positions(int(j), p)
    return SearchTargets(positions, targets.objects, share, targets.searched, targets.swept)


def searched_weights(weights: np.ndarray, targets: SearchTargets, lam_now, share: str = "mass", boost: float = 1.0,
                     max_lambda: float = np.inf, guard: str = "none") -> np.ndarray:
    """``weights`` (targets, p), each target's share of its object's weight, with the targets of
    every object ``targets`` searches whose λ_max now (``lam_now`` (n,)) is at most ``max_lambda``
    paying more: with ``share`` ``"top"`` divided by the largest share among that object's targets
    (the likeliest pays the whole weight), and times ``boost``. ``guard`` limits which of them do:
    ``"none"`` all, ``"likeliest"`` only the one with the smallest λ_max now (ties: the lower
    index), ``"alone"`` all only when ``targets`` searches a single object (else none).

    Why: a searched object's weight is split among its seven targets, so each weighs less than a
    look at a tracked object and the plans put the search off while the object's cloud spreads;
    a lost object found at once is what the planner needs most (docs/tracking-history.md, "Where the gap
    is": planning lost objects on the truth closes 24 of the 31 points of steps all tracked
    between the real and the clairvoyant planner at 20 objects).
    """
    if share not in SEARCH_SHARES:
        raise ValueError(f"share: must be one of {SEARCH_SHARES}, got {share!r}")
    if guard not in SEARCH_BOOST_GUARDS:
        raise ValueError(f"guard: must be one of {SEARCH_BOOST_GUARDS}, got {guard!r}")
    lam_now = finite_array("lam_now", lam_now, (None,))
    if targets.objects.size and lam_now.size <= targets.objects.max():
        raise ValueError(f"lam_now: expected one value per object ({targets.objects.max() + 1} or more), "
                         f"got {lam_now.size}")
    out = np.array(weights, dtype=np.float64)
    if out.shape[0] != targets.objects.size:
        raise ValueError(f"weights: expected {targets.objects.size} rows (one per target), got {out.shape[0]}")
    if guard == "alone" and targets.searched.size > 1:
        return out
    rows = np.flatnonzero(np.isin(targets.objects, targets.searched))
    owner = targets.objects[rows]
    chosen = lam_now[owner] <= max_lambda
    if guard == "likeliest" and chosen.any():
        candidates = np.unique(owner[chosen])  # sorted, so argmin's tie goes to the lower index
        chosen &= owner == candidates[np.argmin(lam_now[candidates])]
    rows, owner = rows[chosen], owner[chosen]
    if rows.size == 0:
        return out
    if share == "top":
        top = np.zeros(lam_now.size)
        np.maximum.at(top, owner, targets.share[rows])
        out[rows] /= np.maximum(top[owner], 1e-12)[:, None]
    out[rows] *= boost
    return out


def sweep_targets(rig: CameraRig, targets: SearchTargets, lam: np.ndarray, execute: int, step: float, points: int,
                  threshold: float, camera_positions=None) -> SearchTargets:
    """``targets`` plus sweep points for the objects whose azimuth a single look would miss.

    An object that ``targets`` does not search is swept when its azimuth standard deviation
    (:func:`angular_sigma`) from the camera where it is largest, at the middle executed step,
    exceeds ``threshold`` of that camera's azimuth half view. Its ``points`` points on either side
    are its predicted positions turned about that camera's vertical axis (through the camera, at
    every step) by ±s·``step`` rad, s = 1..points: the same elevation and distance from that
    camera, the azimuth shifted. Mean and points share the object's weight in proportion to the
    Gaussian density at their azimuth offset, exp(−(s·step)² / 2σ²).
    """
    step = nonnegative_scalar("step", step, "no sweeps")
    points = positive_int("points", points)
    threshold = positive_scalar("threshold", threshold)
    lam = finite_array("lam", lam, (None, targets.positions.shape[1]))
    n, p = lam.shape
    if n > targets.positions.shape[0]:
        raise ValueError(f"lam: {n} objects, but targets has only {targets.positions.shape[0]} targets")
    if n == 0 or step <= 0:
        return targets
    positions = targets.positions[:n]
    ref = _middle_executed_step(execute, p)
    azimuth_sigma = angular_sigma(rig, positions, lam, camera_positions)[:, :, ref, 1]  # (m, n)
    cam = azimuth_sigma.argmax(axis=0)
    sigma = azimuth_sigma[cam, np.arange(n)]
    swept = np.flatnonzero(sigma > threshold * 0.5 * rig.fov[cam, 1])
    swept = swept[targets.not_searched(n)[swept]]
    if swept.size == 0:
        return targets
    centre = rig.camera_positions(p, camera_positions)[cam[swept]]  # (W, p, 3)
    d = positions[swept] - centre
    offsets = step * np.arange(1, points + 1)
    angles = np.concatenate([offsets, -offsets])  # (2S,)
    cos, sin = np.cos(angles)[None, :, None], np.sin(angles)[None, :, None]
    turned = np.stack([cos * d[:, None, :, 0] - sin * d[:, None, :, 2],
                       np.broadcast_to(d[:, None, :, 1], (swept.size, angles.size, p)),
                       sin * d[:, None, :, 0] + cos * d[:, None, :, 2]], axis=-1)  # (W, 2S, p, 3)
    points_xyz = (centre[:, None] + turned).reshape(-1, p, 3)
    density = np.exp(-0.5 * (angles[None, :] / sigma[swept, None]) ** 2)  # (W, 2S)
    total = 1.0 + density.sum(axis=1)
    share = targets.share.copy()
    share[swept] = 1.0 / total
    return SearchTargets(
        positions=np.concatenate([targets.positions, points_xyz], axis=0),
        objects=np.concatenate([targets.objects, np.repeat(swept, angles.size)]),
        share=np.concatenate([share, (density / total[:, None]).ravel()]),
        searched=targets.searched,
        swept=swept,
    )


#: Fraction of the half view the clairvoyant planner keeps its looks inside the edge: solver
#: tolerances (1e-7) would otherwise turn looks planned exactly on the edge into misses.
CLAIRVOYANT_MARGIN = 0.05


def clairvoyant_policy(policy: ImprovedPolicy | None) -> ImprovedPolicy:
    """``policy`` for planning on true positions: nothing needs searching (``search_spread`` 0)
    or sweeping (``sweep_step`` 0), and no σ-margins (``margin_sigmas`` 0), only
    :data:`CLAIRVOYANT_MARGIN` of the half view."""
    pol = policy or ImprovedPolicy()
    return replace(pol, search_spread=0.0, sweep_step=0.0, margin_sigmas=0.0, min_margin_fraction=CLAIRVOYANT_MARGIN,
                   max_margin_fraction=max(CLAIRVOYANT_MARGIN, pol.max_margin_fraction))


#: Steps executed per plan in the paper (its e): the paper mode's, unless a scenario says otherwise.
PAPER_EXECUTE = 15


def executed_steps(mode: str, policy: ImprovedPolicy | None = None, paper: int = PAPER_EXECUTE) -> int:
    """Steps e executed per plan in ``mode``: ``paper`` in the paper mode (a scenario's
    ``run.execute``), the policy's ``execute`` in the improved one."""
    return (policy or ImprovedPolicy()).execute if mode == "improved" else paper


def forecast_steps(mode: str, horizon: int, policy: ImprovedPolicy | None = None) -> int:
    """Steps the Kalman forecast must cover for :func:`cycle_inputs`: the horizon, plus the
    improved mode's lookahead."""
    return horizon + ((policy or ImprovedPolicy()).lookahead if mode == "improved" else 0)


def object_weights(rig: CameraRig, positions: np.ndarray, lam_ahead: np.ndarray, execute: int,
                   policy: ImprovedPolicy, unobserved=None) -> np.ndarray:
    """(n, p) what a look at each object at each step weighs in the improved mode, before its
    weight is shared among its targets: :func:`executed_weights` of ``lam_ahead`` (λ_max at each
    step, or ``lookahead`` steps later), near objects weighed up by :func:`near_factor` at their
    ``positions`` (n, p, 3), objects in ``unobserved`` (n,) bool by ``unobserved_boost``."""
    pol = policy
    if pol.near_distance > 0:  # the distance at the look's own step (with a lookahead, λ is later)
        lam_ahead = lam_ahead * near_factor(rig, positions, pol.near_distance, measure=pol.near_measure)
    weights = executed_weights(lam_ahead, execute, pol.late_weight, pol.weight_cap, pol.weight_curve,
                               pol.weight_scale, pol.weight_decay)
    if unobserved is not None and pol.unobserved_boost != 1.0:
        n = positions.shape[0]
        young = np.asarray(unobserved, dtype=bool)
        if young.shape != (n,):
            raise ValueError(f"unobserved: expected a bool array of shape ({n},), got {young.shape}")
        weights[young] *= pol.unobserved_boost
    return weights


def cycle_inputs(mode: str, rig: CameraRig, positions, pos_cov, lam, execute: int,
                 policy: ImprovedPolicy | None = None, backend: str = "rust", unobserved=None, beliefs=None) -> dict:
    """Keyword arguments for :func:`camcoord_rs.plan`: ``objects`` (the targets: the predicted
    means, plus search and sweep points in the improved mode), ``weights`` and, in the improved mode,
    ``look_margin``, ``max_looks`` and ``look_decay``; and ``targets`` (a :class:`SearchTargets`, not for plan).

    ``positions`` (n, q, 3), ``pos_cov`` (n, q, 3, 3) and ``lam`` (n, q) come from a forecast
    over q = :func:`forecast_steps` steps; the plan covers the first p = q − lookahead.
    ``unobserved`` (n,) bool marks the objects not measured since detection (``unobserved_boost``).
    ``beliefs`` (a :class:`~camcoord_rs.belief.LostBeliefs`, improved mode): searched objects
    that have a particle cloud are searched on it (:func:`belief_search_targets`).
    """
    if mode not in MODES:
        raise ValueError(f"mode: must be one of {MODES}, got {mode!r}")
    p = positions.shape[1] - forecast_steps(mode, 0, policy)
    if p < 1:
        raise ValueError(f"positions: the forecast must cover more than the lookahead, got {positions.shape[1]} steps")
    lam_ahead = lam[:, positions.shape[1] - p:]
    positions, pos_cov, lam = positions[:, :p], pos_cov[:, :p], lam[:, :p]
    if mode == "paper":
        return {"objects": positions, "weights": paper_weights(pos_cov, backend=backend),
                "targets": SearchTargets.plain(positions)}
    pol = policy or ImprovedPolicy()
    n = positions.shape[0]
    targets = search_targets(rig, positions, pos_cov, lam, execute, pol.search_spread, pol.search_threshold,
                             pol.max_searched)
    if beliefs is not None:
        targets = belief_search_targets(targets, beliefs)
    targets = sweep_targets(rig, targets, lam, execute, pol.sweep_step, pol.sweep_points, pol.sweep_threshold)
    weights = object_weights(rig, positions, lam_ahead, execute, pol, unobserved)
    if pol.hit_power > 0:
        # a searched object's points carry their own odds (their Gaussian share): only the rest
        plain = np.flatnonzero(targets.not_searched(n))
        weights[plain] *= hit_probability(rig, positions[plain], lam[plain]) ** pol.hit_power
    margin = angular_margin(rig, positions, lam, pol.margin_sigmas, pol.max_margin_fraction,
                            min_fraction=pol.min_margin_fraction)
    # A searched object's points cover its uncertainty: no margin on them or on its mean. Sweep
    # points cover the azimuth of theirs: no margin on them either (the mean keeps its own).
    margin[:, targets.searched] = 0.0
    margin = np.concatenate([margin, np.zeros((rig.m, targets.objects.size - n) + margin.shape[2:])], axis=1)
    weights = np.maximum(weights[targets.objects] * targets.share[:, None], 1e-12)
    if pol.search_share != "mass" or pol.search_boost != 1.0:
        weights = searched_weights(weights, targets, lam[:, 0], pol.search_share, pol.search_boost,
                                   pol.search_boost_max_lambda, pol.search_boost_guard)
    return {
        "objects": targets.positions,
        "weights": weights,
        "look_margin": margin,
        "max_looks": pol.max_looks,
        "look_decay": pol.look_decay,
        "targets": targets,
    }


#: A tour's slew ends within this fraction of its object's half view (per axis): the object is in
#: view there, with room left for the look search to place it.
TOUR_TOLERANCE = 0.5
#: Or-opt passes of the tour's search over the objects (session 24's; a third rarely moves one).
TOUR_SWEEPS = 2


def tour_arrivals(rig: CameraRig, state: CameraState, angles, due, todo, dt: float, sweeps: int = TOUR_SWEEPS,
                  backend: str = "rust") -> np.ndarray:
    """A tour of the cameras over the next T steps: when it reaches each object.

    The objects in ``todo`` are taken in the order they fall due, each by the camera that reaches
    it first, its angles taken where the camera will meet it; a slew is timed per axis from the
    camera's current rates at full speed through the object (a camera need not stop to see an
    object for one step), to within :data:`TOUR_TOLERANCE` of the half view, the slower axis
    deciding. ``sweeps`` passes of an or-opt search then move one object at a time to the place,
    in any camera's sequence, that lowers the summed lateness (steps past due) most.
    Docs/tracking-history.md, "A tour across cycles (session 24)".

    Parameters
    ----------
    rig : CameraRig
    state : CameraState
        Where the cameras are now (the tour starts at step 0 from its angles and rates).
    angles : (m, n, T, 2) array
        Every object's local angles from every camera over the tour's steps (rad; azimuth
        unwrapped against ``state``, as :func:`~camcoord_rs.local_angles` with ``theta0`` gives).
    due : (n,) int array
        The step each object falls due (T or more: not within the tour).
    todo : (n,) bool array
        The objects the tour visits.
    dt : float
        Step length (s).
    sweeps : int >= 0
        Or-opt passes (0: the deadline order only).
    backend : {"rust", "numpy"}
        ``rust/src/tour.rs`` or its Python twin; both return the same tour.

    Returns
    -------
    (n,) int64 array
        The step at which the tour reaches each object, −1 where it does not (not in ``todo``,
        or left over once every camera's sequence runs past the tour).
    """
    backend_name(backend)
    m = rig.m
    a = finite_array("angles", angles, (m, None, None, 2)).astype(np.float64)
    n, steps = a.shape[1], a.shape[2]
    if steps < 1:
        raise ValueError("angles: the tour needs at least one step")
    due = np.asarray(due)
    if due.shape != (n,) or not np.issubdtype(due.dtype, np.integer):
        raise ValueError(f"due: expected an int array of shape ({n},), got {due.dtype} {due.shape}")
    todo = np.asarray(todo)
    if todo.shape != (n,) or todo.dtype != bool:
        raise ValueError(f"todo: expected a bool array of shape ({n},), got {todo.dtype} {todo.shape}")
    rig.check_state(state)
    dt = positive_scalar("dt", dt)
    sweeps = positive_int("sweeps", sweeps, minimum=0)
    # the largest rate and acceleration usable in either direction, per camera and axis
    rate = np.minimum(-rig.rate_limits[..., 0], rig.rate_limits[..., 1])
    acc = np.minimum(-rig.accel_limits[..., 0], rig.accel_limits[..., 1])
    for name, lim in (("rate_limits", rate), ("accel_limits", acc)):
        if not np.all(np.isfinite(lim) & (lim > 0)):
            raise ValueError(f"rig.{name}: the tour needs finite limits on both sides of 0 on every axis, "
                             f"got {getattr(rig, name).tolist()}")
    tol = TOUR_TOLERANCE * 0.5 * np.asarray(rig.fov, dtype=np.float64)
    args = (a, due.astype(np.int64), todo, np.asarray(state.angles, dtype=np.float64),
            np.asarray(state.rates, dtype=np.float64), rate, acc, tol, dt, sweeps)
    if backend == "rust":
        return _core.tour_arrivals(*args)
    return _np_tour.tour_arrivals(*args)


def tour_boosted(rig: CameraRig, state: CameraState, positions, lam, searched, policy: ImprovedPolicy, window: int,
                 dt: float, backend: str = "rust") -> np.ndarray:
    """(n,) bool: the objects whose weights ``policy.tour_boost`` multiplies this cycle.

    An object falls due at the first step its forecast λ_max passes ``policy.tour_due``; the
    objects searched this cycle (``searched``, their looks go to the search) and those already past
    due (the search and the sweeps look for them) are left out of the tour
    (:func:`tour_arrivals`); boosted are those it reaches within ``window`` steps (the plan's
    horizon) with at most ``policy.tour_slack`` steps to spare before they fall due: what the
    one-cycle objective cannot see, an object due after the horizon that only a camera leaving
    now reaches in time.

    Parameters
    ----------
    rig : CameraRig
    state : CameraState
    positions : (n, T, 3) array
        The objects' forecast (or true) positions over the tour's T = ``policy.tour_steps`` steps,
        step 0 now (world units).
    lam : (n, T) array
        λ_max of their forecast position covariances (length²).
    searched : (L,) int array
        Objects searched this cycle (:attr:`SearchTargets.searched`).
    policy : ImprovedPolicy
    window : int >= 1
        Steps of the plan (its horizon).
    dt : float
    backend : {"rust", "numpy"}
    """
    backend_name(backend)
    pos = finite_array("positions", positions, (None, None, 3))
    n, steps = pos.shape[:2]
    lam = finite_array("lam", lam, (n, steps))
    window = positive_int("window", window)
    searched = np.asarray(searched)
    if searched.ndim != 1 or (searched.size and (not np.issubdtype(searched.dtype, np.integer)
                                                 or searched.min() < 0 or searched.max() >= n)):
        raise ValueError(f"searched: expected a 1-d int array of object indices in [0, {n}), got {searched!r}")
    over = lam > policy.tour_due
    due = np.where(over.any(axis=1), np.argmax(over, axis=1), steps)
    todo = ~over[:, 0]
    todo[searched.astype(np.int64)] = False
    angles = local_angles(rig, pos, backend=backend, theta0=state.angles[:, 1])
    reach = tour_arrivals(rig, state, angles, due, todo, dt, backend=backend)
    return (reach >= 0) & (reach < window) & (due - reach <= policy.tour_slack)
