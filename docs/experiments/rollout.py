"""Rollout experiment (session 9, docs/tracking-history.md): choose each cycle's plan among candidates by
simulating the next D cycles with the greedy as base policy (covariances are deterministic given
the looks). An instrumented research loop on private API, not part of the package or its tests.

Env: N, STEPS, SEED, MODE (real|clair), CANDS (GRASP seeds), BOOST (top-U boosted), B (factor),
D (depth), COST (excess|count|steps|capped), TAU0, CAP, RESTARTS, BASE_RESTARTS, OFF=1 (plan()'s
plan only), JUDGE (model|truth|mixed = truth for tracked objects|lost = truth for lost objects),
NEG=1 (search on the package's particle beliefs, planner.search_belief = "particles", which then also
judge the clouded objects' sightings; NEG=0: search_belief = "gaussian", session 9's default), NPS,
PLAN_BUDGET (s; plan()'s budget per cycle instead of e·Δt, so that plan and rollout share one cycle).
Prints one JSON line: metric (95th percentile of max λ_max over the window), steps_ok, objok."""
import copy, json, os, time
from dataclasses import replace
import numpy as np
from camcoord_rs.scenario import load_scenario, paper_scenario_path
from camcoord_rs.experiment import simulate
from camcoord_rs import horizon as H, experiment as E
from camcoord_rs.milp import build_milp
from camcoord_rs.solve import greedy_accels, _candidate, _plan_valuer, DEFAULT_FOV_MARGIN
from camcoord_rs.policy import cycle_inputs, clairvoyant_policy
from camcoord_rs.rig import CameraState
from camcoord_rs.geometry import in_view, local_angles, wrap_angle
from camcoord_rs.policy import angular_sigma, _erf
from camcoord_rs.tracking import POSITION as POS
from camcoord_rs.tracking import lambda_max

env = lambda k, d: type(d)(os.environ.get(k, d))
N, STEPS, SEED = env("N", 20), env("STEPS", 1000), env("SEED", 0)
CLAIR = env("MODE", "clair") == "clair"
RCLAIR = CLAIR or env("JUDGE", "model") == "truth"
CANDS, BOOST, B, D = env("CANDS", 8), env("BOOST", 6), env("B", 10.0), env("D", 4)
COST, OFF, TAU0 = env("COST", "excess"), env("OFF", 0), env("TAU0", 5.0)
FIRST = min(199, STEPS // 2)
CAP = env("CAP", 100.0)
RESTARTS = env("RESTARTS", 30)
BASE_RESTARTS = env("BASE_RESTARTS", 0)

WORLD = {}
stats = {"chosen_base": 0, "cycles": 0, "t": []}


def world_future(world, steps):
    ahead = copy.deepcopy(world)
    pos = np.empty((world.n, steps, 3)); resp = np.zeros((world.n, steps), bool)
    pos[:, 0] = world.positions
    for k in range(1, steps):
        resp[:, k] = ahead.step()
        pos[:, k] = ahead.positions
        ahead._measurement_noise()
    return pos, resp


NEG = env("NEG", 0)
NPS = env("NPS", 200)
PLAN_BUDGET = env("PLAN_BUDGET", 0.0)
BASE = H.RecedingHorizon


class Roll(BASE):
    def __init__(self, *a, **k):
        super().__init__(*a, **k)
        if PLAN_BUDGET > 0:  # plan()'s share of the cycle, the rest left for the rollout
            self.plan_options["time_limit"] = PLAN_BUDGET

    def replan(self):
        t0 = time.perf_counter()
        base = super().replan()
        if OFF:
            return base
        world = WORLD["w"]
        e, p, dt, rig, bank = self.execute, self.horizon, self.dt, self.rig, self.bank
        T = (D + 1) * e + p
        truth, resp_truth = world_future(world, T + 1)
        resp = resp_truth
        F, Q = bank.transition, bank.process_noise
        R = bank.meas_var
        P_now = np.array(bank.covs, dtype=np.float64)
        if RCLAIR:
            fut = truth
        else:  # real: rollout positions from the filter's mean prediction; landing = reset
            x = np.array(bank.means, dtype=np.float64)
            fut = np.empty((bank.n, T + 1, 3)); resp = np.zeros((bank.n, T + 1), bool)
            fut[:, 0] = bank.positions
            landed = np.zeros(bank.n, bool)
            for k in range(1, T + 1):
                x = x @ F.T
                fut[:, k] = x[:, POS]
                new = (~landed) & (fut[:, k, 1] <= 0)
                resp[:, k] = new; landed |= new
            self._landed_by = np.cumsum(resp, axis=1) > 0
            self._tr = np.zeros(bank.n, bool)
            if os.environ.get("JUDGE") in ("mixed", "lost"):  # truth for objects tracked now (mixed) or lost now (lost)
                tr = lambda_max(P_now[:, :3, :3]) <= 10.0
                if os.environ.get("JUDGE") == "lost":
                    tr = ~tr
                fut[tr] = truth[tr]; resp[tr] = resp_truth[tr]; self._landed_by[tr] = False
                self._tr = tr
        self._cloud_pos = {}
        if NEG and not RCLAIR:
            Fk = np.stack([np.linalg.matrix_power(F, kk) for kk in range(T + 1)])
            for j in np.flatnonzero(self.beliefs.active):
                X, w = self.beliefs.states[j], self.beliefs.weights[j]
                idx = np.random.default_rng(j).choice(len(w), size=NPS, p=w / w.sum())
                self._cloud_pos[j] = np.einsum("kab,nb->nka", Fk[:, POS, :], X[idx])  # (NPS, T+1, 3)
        state, pos, weights, opts = self.last_problem
        model = build_milp(rig, state, pos, weights, dt, **opts)
        value = _plan_valuer(weights, model)
        lm = opts.get("look_margin")
        cands = [("base", base.accels)]
        for s in range(1, CANDS + 1):
            cands.append((f"seed{s}", greedy_accels(model, rig, state, weights, dt, DEFAULT_FOV_MARGIN, lm,
                                                     restarts=RESTARTS, seed=s)))
        if BOOST:
            lam_end = self._forecast_lambda[:, -1]
            top = np.argsort(-lam_end)[:BOOST]
            for j in top:
                w2 = weights.copy(); w2[j] *= B
                cands.append((f"boost{j}", greedy_accels(model, rig, state, w2, dt, DEFAULT_FOV_MARGIN, lm,
                                                          restarts=RESTARTS, seed=99)))
        best, best_cost = None, np.inf
        for name, acc in cands:
            c = _candidate(rig, state, acc, dt, model, value, name)
            if c is None:
                continue
            cost = self.rollout_cost(c, P_now, F, Q, R, fut, resp, T)
            if cost < best_cost - 1e-9:
                best, best_cost = c, cost
        stats["cycles"] += 1
        if best is None or best.source == "base":
            stats["chosen_base"] += 1
        else:
            looks = np.zeros((rig.m, pos.shape[0], p), bool)
            base = H.Plan(best.angles, best.rates, best.accels, best.sees, looks, best.value, np.nan, np.nan,
                          np.nan, "rollout", best.source, 0.0, dt)
            self.current_plan = base
        stats["t"].append(time.perf_counter() - t0)
        return base

    def seen_prob(self, cam, pos, P, F, Q, k0):
        # chance each object is in some camera's box at each of the e steps: Gaussian angular
        # error about the predicted mean (sigma from lambda_max propagated without looks)
        e = cam.shape[1]
        Pc = P.copy(); lam = np.empty((P.shape[0], e))
        for k in range(e):
            Pc = F @ Pc @ F.T + Q
            lam[:, k] = lambda_max(Pc[:, :3, :3])
        ang = local_angles(self.rig, pos)  # (m, n, e, 2)
        sig = angular_sigma(self.rig, pos, lam)  # (m, n, e, 2)
        eps = ang - cam[:, None, :, :]
        eps[..., 1] = wrap_angle(eps[..., 1])
        half = 0.5 * self.rig.fov[:, None, None, :]
        sq = np.sqrt(2.0) * np.maximum(sig, 1e-12)
        per = 0.5 * (_erf((half - eps) / sq) - _erf((-half - eps) / sq))
        pc = np.prod(per, axis=-1)  # (m, n, e)
        pr = 1.0 - np.prod(1.0 - pc, axis=0)
        pr[self._landed_by[:, k0 + 1:k0 + e + 1]] = 0.0
        for j, cp in self._cloud_pos.items():  # particle belief, with the rollout's own negative information
            vis = in_view(self.rig, cam, cp[:, k0 + 1:k0 + e + 1]).any(axis=0)  # (NPS, e)
            alive = self._alive[j]
            for k in range(e):
                new = alive & vis[:, k]
                pr[j, k] = new.sum() / NPS
                alive &= ~vis[:, k]
        return pr

    def rollout_cost(self, c, P, F, Q, R, fut, resp, T):
        rig, e, p, dt = self.rig, self.execute, self.horizon, self.dt
        P = P.copy()
        self._alive = {j: np.ones(NPS, bool) for j in getattr(self, "_cloud_pos", {})}
        lam_hist = np.empty((P.shape[0], T))
        angles, rates, accels = c.angles, c.rates, c.accels
        k0 = 0
        for d in range(D + 1):
            if d > 0:  # base policy from state at step k0
                st = CameraState(angles[:, e], rates[:, e], accels[:, e])
                # forecast covariances without looks
                Pf = np.empty((P.shape[0], p, 3, 3)); Pc = P.copy()
                Pf[:, 0] = Pc[:, :3, :3]
                for k in range(1, p):
                    Pc = F @ Pc @ F.T + Q
                    r = resp[:, k0 + k]
                    if r.any(): Pc[r] = np.eye(9)
                    Pf[:, k] = Pc[:, :3, :3]
                lam = lambda_max(Pf.reshape(-1, 3, 3)).reshape(P.shape[0], p)
                posf = fut[:, k0:k0 + p]
                pol = clairvoyant_policy(self.policy) if RCLAIR else self.policy
                inp = cycle_inputs(self.mode, rig, posf, Pf, lam, e, pol)
                inp.pop("targets"); w = inp.pop("weights"); obj = inp.pop("objects")
                mo = dict(inp, tighten=True)
                model = build_milp(rig, st, obj, w, dt, **mo)
                acc = greedy_accels(model, rig, st, w, dt, DEFAULT_FOV_MARGIN, inp.get("look_margin"),
                                    restarts=BASE_RESTARTS, seed=0)
                c2 = _candidate(rig, st, acc, dt, model, _plan_valuer(w, model), "roll")
                if c2 is None:
                    return np.inf
                angles, rates, accels = c2.angles, c2.rates, c2.accels
            if RCLAIR:
                seen = in_view(rig, angles[:, 1:e + 1], fut[:, k0 + 1:k0 + e + 1]).any(axis=0).astype(float)  # (n, e)
            else:
                seen = self.seen_prob(angles[:, 1:e + 1], fut[:, k0 + 1:k0 + e + 1], P, F, Q, k0)
                if self._tr.any():
                    seen[self._tr] = in_view(rig, angles[:, 1:e + 1], fut[self._tr, k0 + 1:k0 + e + 1]).any(axis=0)
            for k in range(1, e + 1):
                P = F @ P @ F.T + Q
                r = resp[:, k0 + k]
                if r.any(): P[r] = np.eye(9)
                lam_hist[:, k0 + k - 1] = lambda_max(P[:, :3, :3])
                pr = seen[:, k - 1]
                s = pr > 1e-3
                if s.any():
                    Ps = P[s]; S = Ps[:, :3, :3] + R * np.eye(3)
                    K = Ps[:, :, :3] @ np.linalg.inv(S)
                    P[s] = Ps - pr[s][:, None, None] * (K @ Ps[:, :3, :])
            k0 += e
        L = lam_hist[:, :k0]
        if COST == "count":
            return float((L > 10).sum() + 1e-3 * np.log(L).sum())
        if COST == "steps":
            return float((L.max(0) > 10).sum() * 100 + (L > 10).sum() + 1e-3 * np.log(L).sum())
        if COST == "capped":
            return float(np.clip(np.log(L / TAU0), 0, np.log(CAP / TAU0)).sum())
        return float(np.maximum(np.log(L / TAU0), 0).sum())


E.RecedingHorizon = Roll
from camcoord_rs.sim import world as W
_orig_init = W.PaperWorld.__init__
def _init(self, *a, **k):
    _orig_init(self, *a, **k); WORLD["w"] = self
W.PaperWorld.__init__ = _init

sc = load_scenario(paper_scenario_path())
sc = sc.override(steps=STEPS, mode="improved", realtime=True, clairvoyant=CLAIR, time_limit=0.3, threads=1,
                 policy=replace(sc.policy, search_belief="particles" if NEG else "gaussian"))
t0 = time.time()
run = simulate(sc, N, SEED)
lam = np.array(run.series["max_lambda_max"])[FIRST:]
share = np.array(run.series["tracked_share"])[FIRST:]
print(json.dumps({"N": N, "seed": SEED, "off": OFF, "metric": float(np.percentile(lam, 95)),
                  "steps_ok": float((lam <= 10).mean()), "objok": float(np.mean(share)),
                  "chosen_base": stats["chosen_base"], "cycles": stats["cycles"],
                  "t_med": float(np.median(stats["t"])) if stats["t"] else None, "t_max": float(np.max(stats["t"])) if stats["t"] else None, "wall": time.time() - t0,
                  "env": {k: v for k, v in os.environ.items() if k in ("CANDS", "BOOST", "B", "D", "COST", "TAU0", "RESTARTS", "MODE", "JUDGE", "NEG", "PLAN_BUDGET")}}))
