"""Session 18: weigh a look by what it removes later, not by the uncertainty it finds (docs/tracking-history.md,
"The full study with the particle search; weights for what a look removes").

    python look_gain.py N SEEDS [--variant gain|max|tracked] [--lag L] [--set planner.KEY=VALUE ...]

e.g. ``python look_gain.py 20 0,1,2,3,4,5,6,7,8,9,10,11,12,13,14,15 --variant gain --lag 30``. The
improved mode weighs a look at step k by log(1 + f·λ_max[k] / s) (f the near-object factor, s
``weight_scale``). This script replaces that, for the objects' own targets and their search and
sweep points alike, by the reduction a look at k makes L steps later:

* ``gain``: log(1 + f·λ_no / s) − log(1 + f·λ_look / s), λ_no the forecast λ_max at step k + L
  without any look, λ_look the same after a look at step k (the filter's update at k, then L
  predictions; exact for the bank's per-axis model), so an object whose velocity is poorly known
  (a second look refines it) gains weight and one just seen and well known loses it;
* ``max``: the larger of that and the shipped weight;
* ``tracked``: ``gain`` while λ_max[k] ≤ 10, the shipped weight for objects already lost.

Everything else (step decay, late weight, shares of search and sweep points) stays as shipped.
It then runs ``visit_gaps.py`` (improved mode, real time, 1000 steps) with the remaining arguments
and prints its rows.
"""

import runpy
import sys
from pathlib import Path

import numpy as np

import camcoord_rs.horizon as H
from camcoord_rs import policy as P

VARIANTS = ("gain", "max", "tracked")


def _take(args, flag, default):
    if flag in args:
        at = args.index(flag)
        value = args[at + 1]
        del args[at:at + 2]
        return value
    return default


args = sys.argv[1:]
variant = _take(args, "--variant", "gain")
lag = int(_take(args, "--lag", "30"))
if variant not in VARIANTS:
    raise SystemExit(f"--variant: must be one of {VARIANTS}, got {variant!r}")


def gain_lambdas(bank, p, lag):
    """(λ_no, λ_look), each (n, p): λ_max of the position covariance at step k + lag without a look,
    and after a look at step k (k = 0..p−1 from the bank's current estimate)."""
    f, q, r = bank.transition[:3, :3], bank.process_noise[:3, :3], bank.meas_var
    axes = [np.arange(3 * a, 3 * a + 3) for a in range(3)]  # the model keeps the three axes independent
    cov = np.stack([bank.covs[:, i[:, None], i[None, :]] for i in axes], axis=1)  # (n, 3, 3, 3)
    seq = [cov]
    for _ in range(p + lag - 1):
        seq.append(f @ seq[-1] @ f.T + q)
    prior = np.stack(seq, axis=1)  # (n, p + lag, axis, 3, 3)
    lam_no = prior[:, lag:lag + p, :, 0, 0].max(-1)
    now = prior[:, :p]
    col = now[..., :, 0]
    post = now - col[..., :, None] * col[..., None, :] / (now[..., 0, 0][..., None, None] + r)
    f_lag, q_lag, power = np.linalg.matrix_power(f, lag), np.zeros((3, 3)), np.eye(3)
    for _ in range(lag):
        q_lag, power = q_lag + power @ q @ power.T, f @ power
    lam_look = (f_lag @ post @ f_lag.T + q_lag)[..., 0, 0].max(-1)
    return lam_no, lam_look


_bank = {}
_plain_replan, _plain_inputs = H.RecedingHorizon.replan, H.cycle_inputs


def replan(self):
    _bank["bank"] = self.bank
    return _plain_replan(self)


def cycle_inputs(mode, rig, positions, pos_cov, lam, execute, policy=None, backend="rust", unobserved=None,
                 beliefs=None):
    out = _plain_inputs(mode, rig, positions, pos_cov, lam, execute, policy, backend, unobserved=unobserved,
                        beliefs=beliefs)
    if mode != "improved":
        return out
    pol = policy or P.ImprovedPolicy()
    p = positions.shape[1]
    lam = lam[:, :p]
    lam_no, lam_look = gain_lambdas(_bank["bank"], p, lag)
    near = P.near_factor(rig, positions, pol.near_distance, measure=pol.near_measure) if pol.near_distance > 0 else 1.0
    s = pol.weight_scale
    gain = np.log1p(near * lam_no / s) - np.log1p(near * lam_look / s)
    shipped = np.log1p(near * lam / s)
    w = {"gain": gain, "max": np.maximum(gain, shipped), "tracked": np.where(lam <= 10.0, gain, shipped)}[variant]
    # the shipped step decay, late weight and cap on these weights ("linear": taken as they are)
    w = P.executed_weights(np.maximum(w, 0.0), execute, pol.late_weight, pol.weight_cap, "linear", 1.0,
                           pol.weight_decay)
    targets = out["targets"]
    out["weights"] = np.maximum(w[targets.objects] * targets.share[:, None], 1e-12)
    return out


H.RecedingHorizon.replan = replan
H.cycle_inputs = cycle_inputs
print(f"look weights: {variant}, lag {lag} steps")
sys.argv = [str(Path(__file__).with_name("visit_gaps.py"))] + args
runpy.run_path(sys.argv[0], run_name="__main__")
