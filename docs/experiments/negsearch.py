"""Negative information for re-acquisition (session 9): a particle cloud per uncertain object,
propagated with the world's motion model, particles the cameras had in view while the object was
not seen are dropped; the search points of searched objects become the cloud's weighted k-means
clusters (positions propagated over the horizon, shares = cluster weights).
An instrumented research loop on private API (docs/tracking.md), not part of the package or its tests.
Env: N, STEPS, SEED, OFF, NP (particles), LAMP (lambda_max from which a cloud is kept), EPS (weight of
a particle that was in view while the object was not seen)."""
import json, os, time
import numpy as np
import camcoord_rs as cc
from camcoord_rs import horizon as H, experiment as E, policy as POL
from camcoord_rs.scenario import load_scenario, paper_scenario_path
from camcoord_rs.geometry import in_view
from camcoord_rs.tracking import lambda_max, POSITION
from camcoord_rs.experiment import simulate

env = lambda k, d: type(d)(os.environ.get(k, d))
N, STEPS, SEED, OFF = env("N", 20), env("STEPS", 1000), env("SEED", 0), env("OFF", 0)
NP, LAMP, EPS = env("NP", 1000), env("LAMP", 3.0), env("EPS", 1e-3)
FIRST = min(199, STEPS // 2)
rng = np.random.default_rng(12345 + SEED)
CTRL = {}
st = {"replaced": 0, "reinit": 0}


class Neg(H.RecedingHorizon):
    def __init__(self, *a, **k):
        super().__init__(*a, **k)
        self.clouds = {}  # j -> (X (NP, 9), w (NP,))
        d, V = np.linalg.eigh(self.bank.process_noise)
        self._qs = V * np.sqrt(np.maximum(d, 0))[None, :]
        CTRL["c"] = self

    def _init_cloud(self, j):
        L = np.linalg.cholesky(self.bank.covs[j] + 1e-12 * np.eye(9))
        X = self.bank.means[j] + rng.standard_normal((NP, 9)) @ L.T
        self.clouds[j] = [X, np.full(NP, 1.0 / NP)]

    def predict(self):
        super().predict()
        F = self.bank.transition
        for j, c in self.clouds.items():
            c[0] = c[0] @ F.T + rng.standard_normal((NP, 9)) @ self._qs.T

    def update(self, mask, z):
        super().update(mask, z)
        if OFF:
            return
        mask = np.asarray(mask, bool)
        lam = lambda_max(self.bank.position_covs)
        angles = self.state.angles
        for j in list(self.clouds):
            if mask[j] or lam[j] <= LAMP:
                del self.clouds[j]
        for j in np.flatnonzero((lam > LAMP) & ~mask):
            if j not in self.clouds:
                self._init_cloud(j)
                continue
            X, w = self.clouds[j]
            vis = in_view(self.rig, angles[:, None, :], X[:, POSITION][:, None, :])[:, :, 0].any(axis=0)
            w = np.where(vis, w * EPS, w)
            s = w.sum()
            if s <= 1e-300 or not np.isfinite(s):
                self._init_cloud(j); st["reinit"] += 1; continue
            w = w / s
            if 1.0 / np.sum(w * w) < NP / 2:  # systematic resampling
                u = (rng.random() + np.arange(NP)) / NP
                idx = np.minimum(np.searchsorted(np.cumsum(w), u), NP - 1)
                X, w = X[idx], np.full(NP, 1.0 / NP)
            self.clouds[j] = [X, w]

    def reset_clouds(self, idx):
        for j in idx:
            self.clouds.pop(int(j), None)


def kmeans(P, w, k, iters=6):
    c = P[rng.choice(len(P), size=k, replace=False, p=w)]
    for _ in range(iters):
        lab = np.argmin(((P[:, None, :] - c[None]) ** 2).sum(-1), axis=1)
        for i in range(k):
            m = lab == i
            if w[m].sum() > 0:
                c[i] = (w[m, None] * P[m]).sum(0) / w[m].sum()
    lab = np.argmin(((P[:, None, :] - c[None]) ** 2).sum(-1), axis=1)
    return lab


_orig_search = POL.search_targets


def search_targets(rig, positions, pos_cov, lam, execute, *a, **k):
    t = _orig_search(rig, positions, pos_cov, lam, execute, *a, **k)
    ctrl = CTRL.get("c")
    if OFF or ctrl is None or t.searched.size == 0:
        return t
    n, p = positions.shape[:2]
    F = ctrl.bank.transition
    Fk = np.stack([np.linalg.matrix_power(F, kk) for kk in range(p)])  # (p, 9, 9)
    pos, share = t.positions.copy(), t.share.copy()
    for l, j in enumerate(t.searched):
        c = ctrl.clouds.get(int(j))
        if c is None:
            continue
        X, w = c
        lab = kmeans(X[:, POSITION], w, 7)
        rows = [int(j)] + list(range(n + 6 * l, n + 6 * l + 6))
        for r, i in zip(rows, range(7)):
            m = lab == i
            wi = w[m].sum()
            if wi <= 0:
                share[r] = 1e-9; continue
            xbar = (w[m, None] * X[m]).sum(0) / wi
            pos[r] = (Fk @ xbar)[:, POSITION]
            share[r] = wi
        st["replaced"] += 1
    return POL.SearchTargets(pos, t.objects, share, t.searched, t.swept)


def install():
    global _orig_reset
    POL.search_targets = search_targets
    E.RecedingHorizon = Neg
    _orig_reset = cc.KalmanBank.reset
    def _reset(self, index, means, covs):
        _orig_reset(self, index, means, covs)
        c = CTRL.get("c")
        if c is not None:
            c.reset_clouds(np.atleast_1d(index))
    cc.KalmanBank.reset = _reset

if __name__ == "__main__":
    install()
    sc = load_scenario(paper_scenario_path()).override(steps=STEPS, mode="improved", realtime=True, time_limit=0.3, threads=1)
    t0 = time.time()
    run = simulate(sc, N, SEED)
    lam = np.array(run.series["max_lambda_max"])[FIRST:]
    share = np.array(run.series["tracked_share"])[FIRST:]
    print(json.dumps({"N": N, "seed": SEED, "off": OFF, "metric": float(np.percentile(lam, 95)),
                      "steps_ok": float((lam <= 10).mean()), "objok": float(np.mean(share)), **st,
                      "chosen_base": 0, "t_med": None, "wall": time.time() - t0}))
