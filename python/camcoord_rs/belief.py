"""Particle beliefs of lost objects: where an object the filters have lost can still be, given
the looks that did not find it.

A Kalman filter learns nothing from a look that misses its object, so the search points of a
lost object (:func:`~camcoord_rs.targets.search_targets`, ± a few standard deviations along its
covariance's axes) stay where the cameras have already looked. :class:`LostBeliefs` keeps, for
every object whose λ_max passes ``start`` while it goes unseen, a cloud of particles drawn from
its filter's Gaussian and moved with the filter's own motion model (constant acceleration, the
same process noise); a particle that was inside some camera's view at a step the object was not
seen is down-weighted to ``miss_weight``, and the cloud is resampled when its effective size
halves. Up to sampling and that weight, the cloud is the posterior of the object's state given
every sighting and every empty look. The cloud is dropped once the object is seen again (its
filter is then good), its λ_max falls back below ``start``, or its filter is restarted
(:meth:`KalmanBank.reset <camcoord_rs.tracking.KalmanBank.reset>`, a new object).

The improved mode plans the search of a lost object on its cloud: the object's predicted mean and
six search points are replaced by the means of seven weighted clusters of the cloud (k-means),
moved over the horizon by the motion model, each paying its cluster's share of the object's
weight. The filters, and so every tracking metric, are unchanged; only where the cameras look
for lost objects is (docs/tracking.md, "Levers").

Everything here is vectorised over objects and particles (NumPy; a few clouds of 1000 particles
cost well under a millisecond per step).
"""

from __future__ import annotations

import numpy as np

from ._validate import finite_array, positive_int, positive_scalar
from .geometry import in_view
from .rig import CameraRig
from .tracking import POSITION

# The λ_max (length²) above which an unseen object gets a cloud. With the 67-step revisit period
# of 20 objects λ_max passes 1 about 14 steps before 3, so a cloud started at 1 records the empty
# looks at the mean that often follow a loss that much sooner.
DEFAULT_START = 1.0


class LostBeliefs:
    """Particle clouds of the objects a bank of filters has lost (see the module docstring).

    Parameters
    ----------
    n : int
        Objects (filters) in the bank.
    transition, process_noise : (9, 9) arrays
        The filters' motion model (``KalmanBank.transition`` / ``process_noise``).
    particles : int >= 10
        Particles per cloud.
    start : float > 0
        λ_max (length²) of the a-posteriori position covariance above which an unseen object gets
        a cloud.
    miss_weight : float in [0, 1)
        Factor on the weight of a particle that was in some camera's view while the object was not
        seen (0: such particles are impossible).
    clusters : int >= 1
        Clusters per searched object (:meth:`search_positions`).
    seed : int
        Seed of the particles' random draws.

    Attributes
    ----------
    active : (n,) bool array
        Objects that have a cloud.
    states : (n, particles, 9) array
        The particles' states (meaningful where ``active``).
    weights : (n, particles) array
        Their normalised weights.
    """

    def __init__(
        self,
        n: int,
        transition,
        process_noise,
        particles: int = 1000,
        start: float = DEFAULT_START,
        miss_weight: float = 1e-3,
        clusters: int = 7,
        seed: int = 0,
    ):
        self.n = positive_int("n", n, minimum=0)
        self.transition = finite_array("transition", transition, (9, 9)).astype(np.float64)
        q = finite_array("process_noise", process_noise, (9, 9)).astype(np.float64)
        self.particles = positive_int("particles", particles, minimum=10)
        self.start = positive_scalar("start", start)
        miss_weight = float(miss_weight)
        if not 0.0 <= miss_weight < 1.0:
            raise ValueError(f"miss_weight: must lie in [0, 1), got {miss_weight}")
        self.miss_weight = miss_weight
        self.clusters = positive_int("clusters", clusters)
        self.rng = np.random.default_rng(seed)
        # Q is singular (one noise source per axis): sample it through its eigen-decomposition
        d, v = np.linalg.eigh(0.5 * (q + q.T))
        self._noise_factor = v * np.sqrt(np.maximum(d, 0.0))[None, :]
        self.active = np.zeros(self.n, dtype=bool)
        self.states = np.zeros((self.n, self.particles, 9))
        self.weights = np.full((self.n, self.particles), 1.0 / self.particles)
        self._restarts = np.zeros(self.n, dtype=np.int64)  # the bank's restart count when each cloud began
        self._powers: np.ndarray | None = None  # (steps, 3, 9) position rows of F^k, see _position_powers

    def _draw(self, idx, means, covs) -> None:
        """(Re)start the clouds of ``idx`` from the Gaussians N(means, covs)."""
        factor = np.linalg.cholesky(covs + 1e-12 * np.eye(9))  # (k, 9, 9)
        z = self.rng.standard_normal((idx.size, self.particles, 9))
        self.states[idx] = means[:, None, :] + np.einsum("kab,kpb->kpa", factor, z)
        self.weights[idx] = 1.0 / self.particles
        self.active[idx] = True

    def predict(self) -> None:
        """Move every cloud one step with the motion model and its process noise."""
        idx = np.flatnonzero(self.active)
        if idx.size == 0:
            return
        noise = self.rng.standard_normal((idx.size, self.particles, 9)) @ self._noise_factor.T
        self.states[idx] = self.states[idx] @ self.transition.T + noise

    def update(self, rig: CameraRig, camera_angles, seen, means, covs, lam, restarts) -> None:
        """Take in one step's looks, after the filters' update.

        Parameters
        ----------
        rig : CameraRig
        camera_angles : (m, 2) array
            Where every camera pointed at this step (rad).
        seen : (n,) bool array
            Objects measured at this step.
        means, covs : (n, 9), (n, 9, 9) arrays
            The filters' a-posteriori estimates.
        lam : (n,) array
            λ_max of their position covariances.
        restarts : (n,) int array
            How often each filter has been restarted (``KalmanBank.restarts``).
        """
        n = self.n
        seen = np.asarray(seen, dtype=bool)
        if seen.shape != (n,):
            raise ValueError(f"seen: expected a bool array of shape ({n},), got {seen.shape}")
        lam = finite_array("lam", lam, (n,))
        restarts = np.asarray(restarts)
        if restarts.shape != (n,):
            raise ValueError(f"restarts: expected shape ({n},), got {restarts.shape}")
        self.active &= ~seen & (lam > self.start) & (restarts == self._restarts)
        # clouds that go on: down-weight the particles some camera had in view
        idx = np.flatnonzero(self.active)
        if idx.size:
            cam = finite_array("camera_angles", camera_angles, (rig.m, 2))
            pts = self.states[idx][:, :, POSITION].reshape(-1, 1, 3)
            looked = in_view(rig, np.broadcast_to(cam[:, None, :], (rig.m, 1, 2)), pts)[:, :, 0].any(axis=0)
            self._down_weight(idx, looked.reshape(idx.size, self.particles), self.miss_weight)
        new = np.flatnonzero(~self.active & ~seen & (lam > self.start))
        if new.size:
            self._draw(new, finite_array("means", means, (n, 9))[new], finite_array("covs", covs, (n, 9, 9))[new])
            self._restarts[new] = restarts[new]

    def _down_weight(self, idx, impossible, factor: float) -> None:
        """Multiply the weights of the particles ``impossible`` ((len(idx), particles) bool) of
        the clouds ``idx`` by ``factor`` and renormalise; a cloud left with no weight is dropped (the
        belief is spent: :meth:`update` starts it over from the filter), and one whose effective
        size falls below half its particles is resampled."""
        w = np.where(impossible, self.weights[idx] * factor, self.weights[idx])
        total = w.sum(axis=1)
        empty = ~(total > 1e-300)
        w = w / np.where(empty, 1.0, total)[:, None]
        self.weights[idx] = w
        self.active[idx[empty]] = False
        ess = 1.0 / np.sum(w * w, axis=1)
        resample = idx[~empty & (ess < 0.5 * self.particles)]
        if resample.size:
            self._resample(resample)

    def _resample(self, idx) -> None:
        """Systematic resampling of the clouds ``idx`` (all at once)."""
        p = self.particles
        u = (self.rng.random((idx.size, 1)) + np.arange(p)[None, :]) / p
        cum = np.cumsum(self.weights[idx], axis=1)
        cum[:, -1] = 1.0
        # one sorted search for every cloud: row r's values shifted by 2r keep the rows apart
        shift = 2.0 * np.arange(idx.size)[:, None]
        pick = np.searchsorted((cum + shift).ravel(), (u + shift).ravel()).reshape(idx.size, p)
        pick = np.minimum(pick - p * np.arange(idx.size)[:, None], p - 1)
        self.states[idx] = np.take_along_axis(self.states[idx], pick[:, :, None], axis=1)
        self.weights[idx] = 1.0 / p

    def clusters_of(self, j: int, iterations: int = 6):
        """Weighted k-means (k-means++ seeding, ``iterations`` Lloyd steps) of object ``j``'s
        particle positions.

        Returns
        -------
        centres : (clusters, 9) array
            Each cluster's weighted mean state.
        shares : (clusters,) array
            Each cluster's share of the cloud's weight (sum 1; 0 for an empty cluster).
        """
        if not self.active[j]:
            raise ValueError(f"j: object {j} has no cloud")
        x, w = self.states[j], self.weights[j]
        pos_t = np.ascontiguousarray(x[:, POSITION].T)  # (3, particles): NumPy is slow on length-3 inner axes
        k = self.clusters
        # k-means++ seeding: each further centre drawn by weight times squared distance to the
        # nearest centre so far, so that separate parts of the belief get clusters of their own
        centres = np.empty((k, 3))
        centres[0] = pos_t[:, self.rng.choice(self.particles, p=w / w.sum())]
        nearest = ((pos_t - centres[0][:, None]) ** 2).sum(axis=0)
        for c in range(1, k):
            odds = w * nearest
            total = odds.sum()
            pick = self.rng.choice(self.particles, p=odds / total) if total > 0 else self.rng.integers(self.particles)
            centres[c] = pos_t[:, pick]
            nearest = np.minimum(nearest, ((pos_t - centres[c][:, None]) ** 2).sum(axis=0))
        # Lloyd steps, in (clusters, particles) layout: squared distances as |c|² − 2 c·p (+ |p|²,
        # the same for every cluster), weighted sums as one product with the assignment matrix
        clusters = np.arange(k)[:, None]
        for _ in range(iterations + 1):
            label = np.argmin((centres * centres).sum(axis=1)[:, None] - 2.0 * centres @ pos_t, axis=0)
            member = (label[None, :] == clusters) * w[None, :]  # (clusters, particles)
            mass = member.sum(axis=1)
            centres = np.where(mass[:, None] > 0, (member @ pos_t.T) / np.maximum(mass, 1e-300)[:, None], centres)
        return (member @ x) / np.maximum(mass, 1e-300)[:, None], mass / mass.sum()

    def search_positions(self, j: int, steps: int):
        """(clusters, steps, 3) the cluster means of object ``j``'s cloud moved over ``steps``
        steps by the motion model (step 0 = now), and their (clusters,) shares."""
        steps = positive_int("steps", steps)
        centres, shares = self.clusters_of(j)
        return np.einsum("kab,cb->cka", self._position_powers(steps), centres), shares

    def _position_powers(self, steps: int) -> np.ndarray:
        """(steps, 3, 9) the position rows of F^k, k = 0..steps − 1 (cached: every cycle asks for
        the same horizon)."""
        if self._powers is None or self._powers.shape[0] < steps:
            powers = np.empty((steps, 9, 9))
            powers[0] = np.eye(9)
            for k in range(1, steps):
                powers[k] = self.transition @ powers[k - 1]
            self._powers = powers[:, POSITION, :]
        return self._powers[:steps]
