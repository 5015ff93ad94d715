//! Look-set search on exact reachable sets: plan quality within a real-time budget.
//!
//! Pan and tilt are independent double integrators with box limits, and a look (object j in
//! view at step k) constrains one camera's angle on each axis to an interval at one step. So
//! whether a camera can make a *set* of looks is, per axis, whether a 1-D double-integrator
//! trajectory passes through intervals at given steps — decided exactly by propagating convex
//! polygons in (angle, rate): the states reachable from the current one that meet every
//! constraint up to step k (forward sets F_k) and the states from which every constraint from
//! k on can still be met (backward sets B_k). Their intersection W_k holds exactly the states at
//! step k of the trajectories that make all the looks, so a further look at k can be added iff
//! its interval meets W_k's angle range on both axes: an O(1) test per candidate.
//!
//! Unlike the greedy (`greedy.rs`), which steers to each look along one trajectory and so
//! commits to it, the search keeps every trajectory that makes the chosen looks open until the
//! end. It builds a look set by randomised greedy insertion and improves it by ruin and recreate
//! (remove some looks, insert greedily again, keep what earns at least as much) until its
//! deadline; the plan is then one trajectory through the final sets. The value searched is the
//! model's objective over the planned looks ((28) with (40): each object its best seen weight).

use std::cmp::Ordering;

use crate::geometry::Dims;
use crate::greedy::{next_u64, uniform, LookInputs};
use crate::milp::{ACCEL, ANGLE, RATE};

/// (angle, rate)
type Pt = [f64; 2];

/// Per camera, the (object, step) of each of its looks.
type Looks = Vec<Vec<(usize, usize)>>;

/// Slack of every half-plane test (rad, rad/time): points this close outside count as inside,
/// so rounding never empties a set that touches its constraint.
const CLIP_TOL: f64 = 1e-12;
/// Points closer than this on both coordinates are merged.
const MERGE_TOL: f64 = 1e-13;
/// Each look's interval is narrowed by this much on either side (rad), so the trajectory
/// through the sets keeps its looks inside the view after rounding, not on its edge.
const LOOK_SLACK: f64 = 1e-9;
/// The returned trajectory keeps each look within (1 − s) of its interval's half width of the
/// middle, s up to this share ([`LookSet::centred_sets`]) ...
const CENTRING_MAX: f64 = 0.9;
/// ... found to 0.9 / 2^8 by bisection.
const CENTRING_ITERATIONS: usize = 8;

/// The angle interval a look keeps its camera in: the object's angle ± its half width, less
/// [`LOOK_SLACK`] (half widths are at least `milp::MIN_HALF_VIEW`, far wider).
#[inline]
fn look_interval(o: f64, h: f64) -> [f64; 2] {
    let h = (h - LOOK_SLACK).max(0.5 * h);
    [o - h, o + h]
}

#[inline]
fn dot(a: Pt, b: Pt) -> f64 {
    a[0] * b[0] + a[1] * b[1]
}

#[inline]
fn cross(o: Pt, a: Pt, b: Pt) -> f64 {
    (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])
}

#[inline]
fn near(a: Pt, b: Pt) -> bool {
    (a[0] - b[0]).abs() < MERGE_TOL && (a[1] - b[1]).abs() < MERGE_TOL
}

/// The order `hull` sorts its points in: by angle, then rate.
#[inline]
fn lex(a: &Pt, b: &Pt) -> Ordering {
    // plain comparisons, cheaper in the sort than `partial_cmp`'s Option: the points are never NaN
    if a[0] < b[0] {
        Ordering::Less
    } else if a[0] > b[0] {
        Ordering::Greater
    } else if a[1] < b[1] {
        Ordering::Less
    } else if a[1] > b[1] {
        Ordering::Greater
    } else {
        Ordering::Equal
    }
}

/// Convex hull of `pts` (reordered) into `out`: counter-clockwise, without collinear points;
/// one or two points when the input is degenerate (a point, a segment).
fn hull(pts: &mut [Pt], out: &mut Vec<Pt>) {
    out.clear();
    pts.sort_by(lex);
    for &q in pts.iter() {
        while out.len() >= 2 && cross(out[out.len() - 2], out[out.len() - 1], q) <= 0.0 {
            out.pop();
        }
        if out.last().is_none_or(|&l| !near(l, q)) {
            out.push(q);
        }
    }
    if out.len() == 1 {
        return;
    }
    let lower = out.len() + 1;
    for &q in pts.iter().rev().skip(1) {
        while out.len() >= lower && cross(out[out.len() - 2], out[out.len() - 1], q) <= 0.0 {
            out.pop();
        }
        out.push(q);
    }
    out.pop(); // the first point again
    if out.len() == 2 && near(out[0], out[1]) {
        out.pop();
    }
}

/// Merges consecutive (and last-first) points that coincide.
fn merge_close(poly: &mut Vec<Pt>) {
    poly.dedup_by(|a, b| near(*a, *b));
    while poly.len() > 1 && near(poly[0], poly[poly.len() - 1]) {
        poly.pop();
    }
}

/// `poly` ∩ {q : n·q ≤ c} (Sutherland–Hodgman on a convex polygon, also for a point or a
/// segment) into `out`.
fn clip(poly: &[Pt], n: Pt, c: f64, out: &mut Vec<Pt>) {
    out.clear();
    let len = poly.len();
    if len == 1 {
        if dot(n, poly[0]) <= c + CLIP_TOL {
            out.push(poly[0]);
        }
        return;
    }
    // each vertex's distance once, carried from one edge to the next
    let (mut a, mut da) = (poly[0], dot(n, poly[0]) - c);
    for i in 0..len {
        let b = if i + 1 < len { poly[i + 1] } else { poly[0] };
        let db = dot(n, b) - c;
        let (ina, inb) = (da <= CLIP_TOL, db <= CLIP_TOL);
        if ina {
            out.push(a);
        }
        if ina != inb {
            let t = (da / (da - db)).clamp(0.0, 1.0);
            out.push([a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])]);
        }
        (a, da) = (b, db);
    }
    merge_close(out);
}

/// Clips `poly` in place to x ∈ [lo, hi] (infinite ends are no constraint) and, with `rate`, to
/// the rate interval too; `tmp` is scratch.
fn clip_box(poly: &mut Vec<Pt>, x: [f64; 2], rate: Option<[f64; 2]>, tmp: &mut Vec<Pt>) {
    let mut planes: [(Pt, f64); 4] = [([0.0; 2], 0.0); 4];
    let mut count = 0;
    let mut add = |n: Pt, c: f64| {
        if c.is_finite() {
            planes[count] = (n, c);
            count += 1;
        }
    };
    add([1.0, 0.0], x[1]);
    add([-1.0, 0.0], -x[0]);
    if let Some(v) = rate {
        add([0.0, 1.0], v[1]);
        add([0.0, -1.0], -v[0]);
    }
    for &(n, c) in &planes[..count] {
        if poly.is_empty() {
            return;
        }
        clip_in_place(poly, n, c, tmp);
    }
}

/// `poly` ∩ {q : n·q ≤ c} in place ([`clip`]); `tmp` is scratch. What `clip` returns when
/// nothing is cut off, without the copy, where nothing is (most steps: the limits and looks
/// bind at a few; most of the planes of B_k in a window).
fn clip_in_place(poly: &mut Vec<Pt>, n: Pt, c: f64, tmp: &mut Vec<Pt>) {
    if poly.iter().all(|&q| dot(n, q) - c <= CLIP_TOL) {
        merge_close(poly);
    } else {
        clip(poly, n, c, tmp);
        std::mem::swap(poly, tmp);
    }
}

/// The half-planes {n·q ≤ c} (unit n) whose intersection is the convex polygon `poly`
/// (counter-clockwise); for a segment or a point, the lines and end caps that pin it down.
fn half_planes(poly: &[Pt], out: &mut Vec<(Pt, f64)>) {
    out.clear();
    match poly.len() {
        0 => {}
        1 => {
            let q = poly[0];
            for n in [[1.0, 0.0], [-1.0, 0.0], [0.0, 1.0], [0.0, -1.0]] {
                out.push((n, dot(n, q)));
            }
        }
        2 => {
            let (a, b) = (poly[0], poly[1]);
            let e = [b[0] - a[0], b[1] - a[1]];
            let len = dot(e, e).sqrt();
            let u = [e[0] / len, e[1] / len];
            let nrm = [u[1], -u[0]];
            out.push((nrm, dot(nrm, a)));
            out.push(([-nrm[0], -nrm[1]], -dot(nrm, a)));
            out.push((u, dot(u, b)));
            out.push(([-u[0], -u[1]], -dot(u, a)));
        }
        len => {
            for i in 0..len {
                let (a, b) = (poly[i], poly[(i + 1) % len]);
                let e = [b[0] - a[0], b[1] - a[1]];
                let l = dot(e, e).sqrt();
                if l < MERGE_TOL {
                    continue;
                }
                // interior on the left of a→b: e_v·x − e_x·v ≤ e_v·a_x − e_x·a_v
                let nrm = [e[1] / l, -e[0] / l];
                out.push((nrm, dot(nrm, a)));
            }
        }
    }
}

/// One axis of one camera: limits, the current state, and the dynamics.
#[derive(Clone, Copy, Debug)]
pub struct AxisModel {
    pub dt: f64,
    pub x: [f64; 2],
    pub v: [f64; 2],
    pub a: [f64; 2],
    /// current angle, rate and (fixed) acceleration
    pub x0: f64,
    pub v0: f64,
    pub a0: f64,
}

impl AxisModel {
    /// Acceleration range of the step from k to k + 1 (the current one is fixed, docs/method.md §2).
    fn accel_range(&self, k: usize) -> [f64; 2] {
        if k == 0 {
            [self.a0, self.a0]
        } else {
            self.a
        }
    }
    fn forward(&self, q: Pt, a: f64) -> Pt {
        let dt = self.dt;
        [q[0] + dt * q[1] + 0.5 * dt * dt * a, q[1] + dt * a]
    }
    fn backward(&self, q: Pt, a: f64) -> Pt {
        let dt = self.dt;
        let v = q[1] - dt * a;
        [q[0] - dt * v - 0.5 * dt * dt * a, v]
    }
}

/// The forward and backward sets of one axis and the angle range W_k of every step.
#[derive(Clone, Debug, Default)]
pub struct AxisSets {
    fwd: Vec<Vec<Pt>>,
    bwd: Vec<Vec<Pt>>,
    /// (lo, hi) angle range of the states at step k on trajectories meeting every constraint
    /// (where `window_known` says; [`AxisSets::window_at`] computes the others)
    pub window: Vec<[f64; 2]>,
    window_known: Vec<bool>,
}

/// Scratch buffers, reused between computations.
#[derive(Default)]
struct Scratch {
    pts: Vec<Pt>,
    tmp: Vec<Pt>,
    /// a set just computed, before [`replace_set`] keeps it
    new: Vec<Pt>,
    planes: Vec<(Pt, f64)>,
}

/// Whether two sets are the same to the bit (the same vertices in the same order).
fn same_set(a: &[Pt], b: &[Pt]) -> bool {
    a.len() == b.len() && a.iter().zip(b).all(|(q, r)| same_bits(*q, *r))
}

/// Puts the set just computed (`new`) in place of `set` unless the two are the same to the
/// bit; whether `set` changed (`new` then holds the old set, to reuse as scratch).
fn replace_set(set: &mut Vec<Pt>, new: &mut Vec<Pt>) -> bool {
    let same = same_set(set, new);
    if !same {
        std::mem::swap(set, new);
    }
    !same
}

/// Into `pts`, the images `step(q, a)` of the vertices q of `poly` for the accelerations at both
/// ends of `ar` (one when they coincide): the points whose hull is the set one step on (forward)
/// or back.
fn images(poly: &[Pt], step: impl Fn(Pt, f64) -> Pt, ar: [f64; 2], pts: &mut Vec<Pt>) {
    pts.clear();
    for &q in poly {
        pts.push(step(q, ar[0]));
        if ar[1] > ar[0] {
            pts.push(step(q, ar[1]));
        }
    }
}

/// Fills `sets` for the angle constraints `cx` (per step; step 0 has no bounds, only looks).
/// Returns false if no trajectory meets them all; the sets are then of no use (those before the
/// step that failed are the new constraints', the rest whatever `sets` held), and every caller
/// computes them afresh or restores kept ones.
fn compute_axis(ax: &AxisModel, cx: &[[f64; 2]], sets: &mut AxisSets, s: &mut Scratch) -> bool {
    let p = cx.len();
    sets.fwd.resize(p, Vec::new());
    sets.bwd.resize(p, Vec::new());
    sets.window.resize(p, [0.0, 0.0]);
    sets.window_known.resize(p, false);
    if !update_axis(ax, cx, None, sets, s) {
        return false;
    }
    for k in 0..p {
        sets.window_at(k, s);
    }
    true
}

/// The propagation of [`compute_axis`], without the windows, for sets already computed for the
/// constraints `old` (None: for none, all computed afresh). F_k depends on the constraints up
/// to k and B_k on those from k on, so only the sets from the first step whose constraint
/// changed are propagated forward, and backward from the last; and where a set comes out as
/// before, to the bit, so does every set up to the next (forward) or previous (backward) step
/// whose constraint changed, which is where the pass goes on (half of the forward sets a
/// search computed came out as before, a third of the backward ones, on recorded cycles of the
/// paper scenario). The same arithmetic, so the same sets to the bit. The windows of the steps
/// whose sets changed are marked unknown (a window kept belongs to sets the same to the bit).
fn update_axis(
    ax: &AxisModel,
    cx: &[[f64; 2]],
    old: Option<&[[f64; 2]]>,
    sets: &mut AxisSets,
    s: &mut Scratch,
) -> bool {
    let p = cx.len();
    let changed = |k: usize| old.is_none_or(|o| !same_bits(o[k], cx[k]));
    let known = &mut sets.window_known;
    if forward_pass(ax, cx, &mut sets.fwd, s, changed, |k| known[k] = false).is_err() {
        return false;
    }
    let Some(mut k) = (0..p).rev().find(|&k| changed(k)) else {
        return true;
    };
    loop {
        s.new.clear();
        if k + 1 == p {
            if p == 1 {
                s.new.extend_from_slice(&sets.fwd[0]);
            } else {
                let [lo, hi] = cx[p - 1];
                let [vlo, vhi] = ax.v;
                s.new
                    .extend_from_slice(&[[lo, vlo], [hi, vlo], [hi, vhi], [lo, vhi]]);
            }
        } else {
            let back = |q, a| ax.backward(q, a);
            images(&sets.bwd[k + 1], back, ax.accel_range(k), &mut s.pts);
            hull(&mut s.pts, &mut s.new);
            clip_box(&mut s.new, cx[k], (k > 0).then_some(ax.v), &mut s.tmp);
        }
        let next = if replace_set(&mut sets.bwd[k], &mut s.new) {
            sets.window_known[k] = false;
            k.checked_sub(1)
        } else {
            // B_k as before: so is every set down to the previous step whose constraint changed
            (0..k).rev().find(|&c| changed(c))
        };
        match next {
            Some(c) => k = c,
            None => return true,
        }
    }
}

impl AxisSets {
    /// The window of step k (computed when first asked for after the sets changed): the angle
    /// range of F_k ∩ B_k.
    fn window_at(&mut self, k: usize, s: &mut Scratch) -> [f64; 2] {
        if self.window_known[k] {
            return self.window[k];
        }
        half_planes(&self.bwd[k], &mut s.planes);
        s.pts.clear();
        s.pts.extend_from_slice(&self.fwd[k]);
        for &(n, c) in &s.planes {
            if s.pts.is_empty() {
                break;
            }
            clip_in_place(&mut s.pts, n, c, &mut s.tmp);
        }
        self.window[k] = if s.pts.is_empty() {
            // rounding only (F_k feasible means some state of it continues): keep F_k's range
            x_range(&self.fwd[k])
        } else {
            x_range(&s.pts)
        };
        self.window_known[k] = true;
        self.window[k]
    }
}

/// The forward sets of one axis for the constraints `cx`, each from the one before, for sets
/// that held for constraints differing from `cx` at the steps `changed` says: from the first
/// such step, and where a set comes out as before, to the bit, on from the next such step
/// ([`update_axis`]). `replaced(k)` for each set replaced. Err(k) when F_k comes out empty (no
/// trajectory meets the constraints up to step k; the sets from k on are then those of the old
/// constraints).
fn forward_pass(
    ax: &AxisModel,
    cx: &[[f64; 2]],
    fwd: &mut [Vec<Pt>],
    s: &mut Scratch,
    changed: impl Fn(usize) -> bool,
    mut replaced: impl FnMut(usize),
) -> Result<(), usize> {
    let p = cx.len();
    let Some(mut k) = (0..p).find(|&k| changed(k)) else {
        return Ok(());
    };
    loop {
        s.new.clear();
        if k == 0 {
            s.new.push([ax.x0, ax.v0]);
            clip_box(&mut s.new, cx[0], None, &mut s.tmp);
        } else {
            let ahead = |q, a| ax.forward(q, a);
            images(&fwd[k - 1], ahead, ax.accel_range(k - 1), &mut s.pts);
            hull(&mut s.pts, &mut s.new);
            clip_box(&mut s.new, cx[k], Some(ax.v), &mut s.tmp);
        }
        if s.new.is_empty() {
            return Err(k);
        }
        let next = if replace_set(&mut fwd[k], &mut s.new) {
            replaced(k);
            Some(k + 1).filter(|&c| c < p)
        } else {
            // F_k as before: so is every set up to the next step whose constraint changed
            (k + 1..p).find(|&c| changed(c))
        };
        match next {
            Some(c) => k = c,
            None => return Ok(()),
        }
    }
}

/// Whether two constraints are the same to the bit: sets computed for one are then exactly the
/// sets a computation for the other gives, so they can be kept.
fn same_bits(a: [f64; 2], b: [f64; 2]) -> bool {
    a[0].to_bits() == b[0].to_bits() && a[1].to_bits() == b[1].to_bits()
}

/// Forward sets kept between feasibility tests whose constraints differ in a few steps only
/// ([`forward_feasible`]).
#[derive(Default)]
struct ForwardSets {
    fwd: Vec<Vec<Pt>>,
    /// the constraints the sets were computed for ...
    cx: Vec<[f64; 2]>,
    /// ... and how many of them (from step 0) are right for those
    valid: usize,
}

/// Whether some trajectory meets every constraint `cx` on the axis: what [`compute_axis`]
/// returns (only its forward pass can fail), from the first step where `cx` differs from the
/// constraints `f` holds sets for.
fn forward_feasible(ax: &AxisModel, cx: &[[f64; 2]], f: &mut ForwardSets, s: &mut Scratch) -> bool {
    let p = cx.len();
    if f.cx.len() != p {
        f.fwd.resize(p, Vec::new());
        f.cx.resize(p, [0.0; 2]);
        f.valid = 0;
    }
    // past `valid` the sets are stale: computed again whatever the constraints
    let (old, valid) = (&f.cx, f.valid);
    let changed = |k: usize| k >= valid || !same_bits(old[k], cx[k]);
    let result = forward_pass(ax, cx, &mut f.fwd, s, changed, |_| {});
    f.cx.copy_from_slice(cx);
    match result {
        Ok(()) => {
            f.valid = p;
            true
        }
        Err(k) => {
            f.valid = k; // F_k is still the old constraints' set (`forward_pass`)
            false
        }
    }
}

fn x_range(poly: &[Pt]) -> [f64; 2] {
    poly.iter()
        .fold([f64::INFINITY, f64::NEG_INFINITY], |r, q| {
            [r[0].min(q[0]), r[1].max(q[0])]
        })
}

/// Accelerations (p) of one trajectory through `sets` (computed and feasible) that aims at the
/// middle of each look's interval (`centres`, per step; None where there is no look): each step
/// takes the constant acceleration that would bring the camera to the next look's centre at its
/// step, clipped to the accelerations that keep the next state in its backward set (so every look
/// is still made); after the last look it brakes. Centred looks keep their objects in view when
/// the predictions are off (the greedy's looks are centred too).
fn extract_axis(
    ax: &AxisModel,
    sets: &AxisSets,
    centres: &[Option<f64>],
    s: &mut Scratch,
) -> Vec<f64> {
    let p = sets.bwd.len();
    let mut acc = vec![0.0; p];
    let mut q = [ax.x0, ax.v0];
    for k in 0..p {
        let ar = ax.accel_range(k);
        if k + 1 == p {
            acc[k] = if k == 0 {
                ax.a0
            } else {
                0.0f64.clamp(ar[0], ar[1])
            };
            break;
        }
        // next state = base + a·d; keep it in B_{k+1}: n·base + a·(n·d) ≤ c for every plane
        let base = ax.forward(q, 0.0);
        let d = [0.5 * ax.dt * ax.dt, ax.dt];
        let (mut lo, mut hi) = (ar[0], ar[1]);
        half_planes(&sets.bwd[k + 1], &mut s.planes);
        for &(n, c) in &s.planes {
            let (nb, nd) = (dot(n, base), dot(n, d));
            if nd.abs() < 1e-300 {
                continue;
            }
            let t = (c - nb) / nd;
            if nd > 0.0 {
                hi = hi.min(t);
            } else {
                lo = lo.max(t);
            }
        }
        let next = (k + 1..p).find_map(|kk| centres[kk].map(|c| (kk, c)));
        let want = match next {
            Some((kk, c)) => {
                let t = (kk - k) as f64 * ax.dt;
                2.0 * (c - q[0] - q[1] * t) / (t * t)
            }
            None => -q[1] / ax.dt,
        };
        let a = if lo <= hi {
            want.clamp(lo, hi)
        } else {
            (0.5 * (lo + hi)).clamp(ar[0], ar[1]) // rounding only
        };
        acc[k] = a;
        q = ax.forward(q, a);
    }
    acc
}

/// One camera's axis models from the input.
fn axis_models(g: &LookInputs, i: usize) -> [AxisModel; 2] {
    [0, 1].map(|axis| {
        let (lim, cur) = (g.limits(i, axis), g.current(i, axis));
        AxisModel {
            dt: g.dt,
            x: lim[ANGLE],
            v: lim[RATE],
            a: lim[ACCEL],
            x0: cur[ANGLE],
            v0: cur[RATE],
            a0: cur[ACCEL],
        }
    })
}

/// What an object's seen weights (sorted, best first) earn under (40): the best of them.
fn object_value(sorted: &[f64]) -> f64 {
    sorted.first().map_or(0.0, |&w| w.max(0.0))
}

/// The search's state: the looks of every camera, their reachable sets, what they earn.
struct LookSet<'a> {
    g: &'a LookInputs<'a>,
    axes: Vec<[AxisModel; 2]>,
    looks: Looks,
    sets: Vec<[AxisSets; 2]>,
    /// (n, p) how many cameras look at object j at step k
    count: Vec<u32>,
    /// per object: the weights of its seen steps, best first
    seen: Vec<Vec<f64>>,
    value: f64,
    s: Scratch,
    cx: Vec<[f64; 2]>,
    /// per camera and axis, the constraints its sets hold for (empty: none yet, or the last
    /// computation failed and left them partial), so [`Self::recompute`] redoes only the steps
    /// that changed
    sets_cx: Vec<[Vec<[f64; 2]>; 2]>,
    /// (n, p) [`Self::gain`] of every look, valid for the objects `gains_valid` says: a look's
    /// gain changes only when its object's looks do
    gains: Vec<f64>,
    gains_valid: Vec<bool>,
    /// (m, n, p, 2) [`look_interval`] of every look and axis (of `angles` and `half`, which are
    /// laid out alike), computed once: the insertions ask for them hundreds of times each
    intervals: Vec<[f64; 2]>,
}

/// A look set with its sets, to go back to without recomputing them ([`LookSet::restore`]).
#[derive(Default)]
struct Snapshot {
    value: f64,
    looks: Looks,
    sets: Vec<[AxisSets; 2]>,
    sets_cx: Vec<[Vec<[f64; 2]>; 2]>,
}

impl Snapshot {
    fn save(&mut self, ls: &LookSet) {
        self.value = ls.value;
        self.looks.clone_from(&ls.looks);
        self.sets.clone_from(&ls.sets);
        self.sets_cx.clone_from(&ls.sets_cx);
    }
}

impl<'a> LookSet<'a> {
    fn new(g: &'a LookInputs<'a>) -> Option<Self> {
        let Dims { m, n, p } = g.dims;
        let mut this = LookSet {
            g,
            axes: (0..m).map(|i| axis_models(g, i)).collect(),
            looks: vec![Vec::new(); m],
            sets: vec![[AxisSets::default(), AxisSets::default()]; m],
            count: vec![0; n * p],
            seen: vec![Vec::new(); n],
            value: 0.0,
            s: Scratch::default(),
            cx: vec![[0.0; 2]; p],
            sets_cx: vec![[Vec::new(), Vec::new()]; m],
            gains: vec![0.0; n * p],
            gains_valid: vec![false; n],
            intervals: g
                .angles
                .iter()
                .zip(g.half)
                .map(|(&o, &h)| look_interval(o, h))
                .collect(),
        };
        for i in 0..m {
            if !this.recompute(i) {
                return None; // not even the plan without looks stays inside the bounds
            }
        }
        Some(this)
    }

    /// The angle interval camera i's look at (j, k) keeps it in on `axis`, from the table.
    #[inline]
    fn interval(&self, i: usize, j: usize, k: usize, axis: usize) -> [f64; 2] {
        let Dims { n, p, .. } = self.g.dims;
        self.intervals[((i * n + j) * p + k) * 2 + axis]
    }

    /// Recomputes camera i's sets from its looks; false if they cannot all be made.
    fn recompute(&mut self, i: usize) -> bool {
        for axis in 0..2 {
            let ax = self.axes[i][axis];
            for (k, c) in self.cx.iter_mut().enumerate() {
                *c = if k == 0 {
                    [f64::NEG_INFINITY, f64::INFINITY]
                } else {
                    ax.x
                };
            }
            for &(j, k) in &self.looks[i] {
                let [lo, hi] = self.interval(i, j, k, axis);
                let c = &mut self.cx[k];
                *c = [c[0].max(lo), c[1].min(hi)];
            }
            if self.cx.iter().any(|c| c[0] > c[1] + CLIP_TOL) {
                return false;
            }
            let done = &mut self.sets_cx[i][axis];
            let sets = &mut self.sets[i][axis];
            let ok = if done.is_empty() {
                compute_axis(&ax, &self.cx, sets, &mut self.s)
            } else {
                update_axis(&ax, &self.cx, Some(done), sets, &mut self.s)
            };
            if !ok {
                done.clear();
                return false;
            }
            done.clone_from(&self.cx);
        }
        true
    }

    /// What seeing object j also at step k adds.
    fn gain(&self, j: usize, k: usize) -> f64 {
        let p = self.g.dims.p;
        if self.count[j * p + k] > 0 {
            return 0.0;
        }
        let w = self.g.weights[j * p + k];
        let seen = &self.seen[j];
        // only a weight above every seen one raises what the object pays
        if seen.first().is_some_and(|&best| best >= w) || w <= 0.0 {
            return 0.0;
        }
        w - object_value(seen)
    }

    fn mark(&mut self, j: usize, k: usize, add: bool) {
        let p = self.g.dims.p;
        let t = j * p + k;
        self.gains_valid[j] = false;
        let w = self.g.weights[t];
        let seen = &mut self.seen[j];
        let before = object_value(seen);
        if add {
            self.count[t] += 1;
            if self.count[t] > 1 {
                return;
            }
            let at = seen.partition_point(|&x| x >= w);
            seen.insert(at, w);
        } else {
            self.count[t] -= 1;
            if self.count[t] > 0 {
                return;
            }
            if let Some(at) = seen.iter().position(|&x| x == w) {
                seen.remove(at);
            }
        }
        let after = object_value(seen);
        self.value += after - before;
    }

    /// Whether camera i can add the look at (j, k) to its looks.
    fn can_add(&mut self, i: usize, j: usize, k: usize) -> bool {
        (0..2).all(|axis| {
            let [lo, hi] = self.interval(i, j, k, axis);
            let w = self.sets[i][axis].window_at(k, &mut self.s);
            lo <= w[1] + CLIP_TOL && hi >= w[0] - CLIP_TOL
        })
    }

    /// Randomised greedy insertion until no look adds anything: each pick uniform among the
    /// feasible looks whose gain is within `alpha` of the best.
    fn recreate(&mut self, rng: &mut u64, alpha: f64, cands: &mut Vec<(f64, usize, usize, usize)>) {
        let Dims { m, n, p } = self.g.dims;
        let mut banned: Vec<usize> = Vec::new();
        loop {
            cands.clear();
            let mut best = 0.0f64;
            for j in 0..n {
                if !self.gains_valid[j] {
                    for k in 0..p {
                        self.gains[j * p + k] = self.gain(j, k);
                    }
                    self.gains_valid[j] = true;
                }
                for k in 0..p {
                    let gain = self.gains[j * p + k];
                    if gain <= 1e-12 || gain < (1.0 - alpha) * best {
                        continue;
                    }
                    for i in 0..m {
                        let t = (i * n + j) * p + k;
                        if self.g.allowed[t] && !banned.contains(&t) && self.can_add(i, j, k) {
                            cands.push((gain, i, j, k));
                            best = best.max(gain);
                        }
                    }
                }
            }
            cands.retain(|c| c.0 >= (1.0 - alpha) * best);
            if cands.is_empty() {
                return;
            }
            let pick = if cands.len() == 1 || alpha <= 0.0 {
                // deterministic: the best (first among equals)
                let mut at = 0;
                for (q, c) in cands.iter().enumerate() {
                    if c.0 > cands[at].0 {
                        at = q;
                    }
                }
                at
            } else {
                (next_u64(rng) % cands.len() as u64) as usize
            };
            let (_, i, j, k) = cands[pick];
            if !self.try_add(i, j, k) {
                banned.push((i * n + j) * p + k);
            }
        }
    }

    /// Adds camera i's look at (j, k) and marks it; false, and nothing changed, when the sets
    /// refuse it although the window test passed (it passes within tolerance: rounding).
    fn try_add(&mut self, i: usize, j: usize, k: usize) -> bool {
        self.looks[i].push((j, k));
        if self.recompute(i) {
            self.mark(j, k, true);
            return true;
        }
        self.looks[i].pop();
        let ok = self.recompute(i);
        debug_assert!(ok);
        false
    }

    /// Adds the looks of `start`, in order, that add something and that the camera can still
    /// make; skips the others (out of range, not allowed, worthless or beyond reach).
    fn add_looks(&mut self, start: &[Look]) {
        let Dims { m, n, p } = self.g.dims;
        for &(i, j, k) in start {
            let makes_sense = i < m && j < n && k < p && self.g.allowed[(i * n + j) * p + k];
            if makes_sense && self.gain(j, k) > 1e-12 && self.can_add(i, j, k) {
                self.try_add(i, j, k);
            }
        }
    }

    /// Removes the looks `drop` selects; recomputes the cameras that lost one.
    fn ruin(&mut self, mut drop: impl FnMut(usize, usize, usize) -> bool) {
        for i in 0..self.looks.len() {
            let before = self.looks[i].len();
            let mut removed = Vec::new();
            self.looks[i].retain(|&(j, k)| {
                let d = drop(i, j, k);
                if d {
                    removed.push((j, k));
                }
                !d
            });
            for (j, k) in removed {
                self.mark(j, k, false);
            }
            if self.looks[i].len() != before {
                let ok = self.recompute(i);
                debug_assert!(ok, "fewer looks are always feasible");
            }
        }
    }

    /// Back to `snap`'s looks and sets. The looks are unmarked and marked again in the order
    /// [`Self::restore_looks`] does, so that `value` accumulates the same rounding.
    fn restore(&mut self, snap: &Snapshot) {
        for i in 0..self.looks.len() {
            for (j, k) in std::mem::take(&mut self.looks[i]) {
                self.mark(j, k, false);
            }
        }
        for (i, l) in snap.looks.iter().enumerate() {
            self.looks[i].clone_from(l);
            for &(j, k) in l {
                self.mark(j, k, true);
            }
        }
        self.sets.clone_from(&snap.sets);
        self.sets_cx.clone_from(&snap.sets_cx);
    }

    /// Back to `looks`, their sets computed anew.
    fn restore_looks(&mut self, looks: &[Vec<(usize, usize)>]) {
        self.ruin(|_, _, _| true);
        for (i, l) in looks.iter().enumerate() {
            self.looks[i] = l.clone();
            for &(j, k) in l {
                self.mark(j, k, true);
            }
            let ok = self.recompute(i);
            debug_assert!(ok);
        }
    }

    /// Per step, the interval camera i's looks keep it in on `axis` (None: no look).
    fn look_intervals(&self, i: usize, axis: usize) -> Vec<Option<[f64; 2]>> {
        let mut iv: Vec<Option<[f64; 2]>> = vec![None; self.g.dims.p];
        for &(j, k) in &self.looks[i] {
            let [lo, hi] = self.interval(i, j, k, axis);
            iv[k] = Some(match iv[k] {
                Some(c) => [c[0].max(lo), c[1].min(hi)],
                None => [lo, hi],
            });
        }
        iv
    }

    /// The constraints of camera i's `axis` with the look at step k (interval `iv[k]`) shrunk
    /// toward its middle by `share[k]`, into `self.cx`.
    fn shrunk_constraints(
        &mut self,
        i: usize,
        axis: usize,
        iv: &[Option<[f64; 2]>],
        share: &[f64],
    ) {
        let x = self.axes[i][axis].x;
        for (k, c) in self.cx.iter_mut().enumerate() {
            let base = if k == 0 {
                [f64::NEG_INFINITY, f64::INFINITY]
            } else {
                x
            };
            *c = match iv[k] {
                Some([a, b]) => {
                    let (mid, h) = (0.5 * (a + b), (1.0 - share[k]) * (0.5 * (b - a)));
                    [base[0].max(mid - h), base[1].min(mid + h)]
                }
                None => base,
            };
        }
    }

    /// Whether the constraints in `self.cx` can all be met on camera i's `axis` (forward sets
    /// in `work`).
    fn feasible(&mut self, i: usize, axis: usize, work: &mut ForwardSets) -> bool {
        self.cx.iter().all(|c| c[0] <= c[1] + CLIP_TOL)
            && forward_feasible(&self.axes[i][axis], &self.cx, work, &mut self.s)
    }

    /// Bisection for the largest share (from `lows`' share up to [`CENTRING_MAX`]) by which the
    /// look at step `at` — or, with None, every look — can shrink toward its middle while the
    /// others keep their shares `lows` and the looks still fit; whether any share tried fit.
    /// `share` and `work` are scratch.
    #[allow(clippy::too_many_arguments)]
    fn largest_share(
        &mut self,
        i: usize,
        axis: usize,
        iv: &[Option<[f64; 2]>],
        lows: &[f64],
        at: Option<usize>,
        share: &mut [f64],
        work: &mut ForwardSets,
    ) -> (f64, bool) {
        let (mut lo, mut hi) = (at.map_or(0.0, |k| lows[k]), CENTRING_MAX);
        let mut fit = false;
        for _ in 0..CENTRING_ITERATIONS {
            let mid = 0.5 * (lo + hi);
            match at {
                None => share.fill(mid),
                Some(k) => {
                    share.copy_from_slice(lows);
                    share[k] = mid;
                }
            }
            self.shrunk_constraints(i, axis, iv, share);
            if self.feasible(i, axis, work) {
                lo = mid;
                fit = true;
            } else {
                hi = mid;
            }
        }
        (lo, fit)
    }

    /// Camera i's sets on `axis` with each look's interval shrunk toward its middle as far as
    /// the looks can still all be made, and the middles. First every look by one share (the
    /// largest ≤ [`CENTRING_MAX`] that fits, by bisection over [`CENTRING_ITERATIONS`] halvings),
    /// then each look in turn further, the others held. A trajectory through these sets keeps
    /// each object that share of the interval's half width inside it: the search's sets only
    /// promise the edge, where a prediction error of a fraction of the view turns a look into a
    /// miss. Dense look sets are taut, so this gains little there (2 × 20 × 30 bench instances:
    /// the looks' median distance from their middles 0.935 → 0.908 of the half width); the
    /// margins the looks are planned with keep their objects inside. The bisections test
    /// feasibility on forward sets alone, recomputed from the step whose constraint changed;
    /// the sets of the shares found are computed once at the end.
    fn centred_sets(&mut self, i: usize, axis: usize) -> (AxisSets, Vec<Option<f64>>) {
        let p = self.g.dims.p;
        let iv = self.look_intervals(i, axis);
        let centres = iv.iter().map(|c| c.map(|c| 0.5 * (c[0] + c[1]))).collect();
        let mut work = ForwardSets::default();
        let mut share = vec![0.0f64; p];
        let mut lows = vec![0.0f64; p];
        let (lo, mut fit) = self.largest_share(i, axis, &iv, &lows, None, &mut share, &mut work);
        lows.fill(lo);
        for k in 0..p {
            if iv[k].is_some() {
                let (low, fits) =
                    self.largest_share(i, axis, &iv, &lows, Some(k), &mut share, &mut work);
                lows[k] = low;
                fit |= fits;
            }
        }
        if !fit {
            // no share fits (rounding only): the search's own sets
            return (self.sets[i][axis].clone(), centres);
        }
        self.shrunk_constraints(i, axis, &iv, &lows);
        let mut best = AxisSets::default();
        let ok = compute_axis(&self.axes[i][axis], &self.cx, &mut best, &mut self.s);
        debug_assert!(ok, "the shares found fit");
        (best, centres)
    }

    fn accels(&mut self) -> Vec<f64> {
        let Dims { m, p, .. } = self.g.dims;
        let mut out = vec![0.0; m * p * 2];
        for i in 0..m {
            for axis in 0..2 {
                let (sets, centres) = self.centred_sets(i, axis);
                let acc = extract_axis(&self.axes[i][axis], &sets, &centres, &mut self.s);
                for (k, a) in acc.into_iter().enumerate() {
                    out[(i * p + k) * 2 + axis] = a;
                }
            }
        }
        out
    }
}

/// How long and how widely [`reach_best`] searches.
#[derive(Clone, Copy, Debug)]
pub struct ReachOptions {
    pub seed: u64,
    /// wall-time limit of the search, the returned trajectory included: no round starts that
    /// the longest so far says would end too late for it (the first greedy insertion always runs)
    pub max_seconds: f64,
    /// stop after this many ruin-and-recreate rounds in a row without a better look set
    pub max_stale: usize,
    /// stop after this many ruin-and-recreate rounds in all (per search): with `max_seconds`
    /// infinite, a bound on work rather than wall time, so the result does not depend on the
    /// machine or its load
    pub max_rounds: usize,
    /// independent searches run side by side (from different seeds; the best is kept)
    pub threads: usize,
    /// start afresh (a randomised greedy insertion) after this many rounds in a row without
    /// improving the current chain's best
    pub restart_after: usize,
    /// threshold accepting: a round's look set is kept when it earns at least the current one
    /// less this share of the best, the share falling linearly to 0 over `max_seconds` (over
    /// `max_rounds` when `max_seconds` is infinite)
    pub threshold: f64,
}

/// What [`reach_best`] found: accelerations (m, p, 2) flat of a trajectory that makes the looks,
/// what the looks earn, and the ruin-and-recreate rounds run (all threads).
pub struct ReachResult {
    pub accels: Vec<f64>,
    pub value: f64,
    pub rounds: usize,
}

/// A look (camera i, target j, step k) for a search to start from ([`reach_best`]'s `start`).
pub type Look = (usize, usize, usize);

/// The best look set found (a deterministic greedy insertion, then ruin and recreate in
/// `opt.threads` independent searches); None when no trajectory stays inside the bounds at all.
///
/// `start`: looks the first search makes before its greedy insertion, in this order, each only
/// where it still adds something and fits (e.g. the previous cycle's looks, shifted by the
/// executed steps: the search then goes on from the last cycle's work instead of from scratch).
/// The other searches start afresh, so a stale start cannot hold every search back.
pub fn reach_best(g: &LookInputs, opt: &ReachOptions, start: &[Look]) -> Option<ReachResult> {
    let started = std::time::Instant::now();
    let threads = opt.threads.max(1);
    let runs: Vec<Option<(f64, Looks, usize)>> = if threads == 1 {
        vec![search(g, opt, opt.seed, start, started)]
    } else {
        std::thread::scope(|scope| {
            let handles: Vec<_> = (0..threads)
                .map(|t| {
                    let start = if t == 0 { start } else { &[] };
                    scope.spawn(move || search(g, opt, search_seed(opt.seed, t), start, started))
                })
                .collect();
            handles
                .into_iter()
                .map(|h| h.join().ok().flatten())
                .collect()
        })
    };
    best_run(g, runs)
}

/// The seed of a problem's search `t` (search 0 keeps the problem's own seed).
fn search_seed(seed: u64, t: usize) -> u64 {
    seed.wrapping_add(0x5851_F42D_4C95_7F2D_u64.wrapping_mul(t as u64))
}

/// The best of a problem's searches, in the order of their seeds, as a trajectory.
fn best_run(g: &LookInputs, runs: Vec<Option<(f64, Looks, usize)>>) -> Option<ReachResult> {
    let rounds = runs.iter().flatten().map(|r| r.2).sum();
    // the best run; ties go to the lowest search, so one search's answer is reproducible
    let mut best: Option<(f64, Looks)> = None;
    for (value, looks, _) in runs.into_iter().flatten() {
        if best.as_ref().is_none_or(|b| value > b.0 + 1e-9) {
            best = Some((value, looks));
        }
    }
    let (value, looks) = best?;
    let mut ls = LookSet::new(g)?;
    ls.restore_looks(&looks);
    Some(ReachResult {
        accels: ls.accels(),
        value,
        rounds,
    })
}

/// One problem of [`reach_best_batch`]: what [`reach_best`] takes.
pub struct ReachProblem<'a> {
    pub inputs: LookInputs<'a>,
    pub options: ReachOptions,
    pub start: Vec<Look>,
}

/// The look searches of many independent problems on one pool of `workers` threads: every
/// search of every problem (`options.threads` of them) is one task, so the cores stay busy
/// whatever the problems' sizes. Each search's time limit counts from its own start, and
/// `deadline` (seconds from the call; inf for none) caps them all: a search that starts after it
/// makes its greedy insertion only. With round limits and no deadline each problem's answer is
/// [`reach_best`]'s for it alone, whatever `workers` and the order of the problems.
pub fn reach_best_batch(
    problems: &[ReachProblem<'_>],
    workers: usize,
    deadline: f64,
) -> Vec<Option<ReachResult>> {
    use rayon::prelude::*;

    let began = std::time::Instant::now();
    let tasks: Vec<(usize, usize)> = problems
        .iter()
        .enumerate()
        .flat_map(|(b, pr)| (0..pr.options.threads.max(1)).map(move |t| (b, t)))
        .collect();
    let run = |&(b, t): &(usize, usize)| {
        let pr = &problems[b];
        let left = (deadline - began.elapsed().as_secs_f64()).max(0.0);
        let opt = ReachOptions {
            max_seconds: pr.options.max_seconds.min(left),
            ..pr.options
        };
        let start: &[Look] = if t == 0 { &pr.start } else { &[] };
        search(
            &pr.inputs,
            &opt,
            search_seed(opt.seed, t),
            start,
            std::time::Instant::now(),
        )
    };
    let pool = (workers > 1)
        .then(|| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(workers)
                .build()
                .ok()
        })
        .flatten();
    let runs: Vec<Option<(f64, Looks, usize)>> = match pool {
        Some(pool) => pool.install(|| tasks.par_iter().map(run).collect()),
        None => tasks.iter().map(run).collect(),
    };
    let mut per_problem: Vec<Vec<Option<(f64, Looks, usize)>>> =
        problems.iter().map(|_| Vec::new()).collect();
    for (&(b, _), r) in tasks.iter().zip(runs) {
        per_problem[b].push(r);
    }
    problems
        .iter()
        .zip(per_problem)
        .map(|(pr, runs)| best_run(&pr.inputs, runs))
        .collect()
}

/// One search: the `start` looks that still fit, the deterministic greedy insertion, then ruin
/// and recreate from `seed` until the deadline, `opt.max_stale` rounds without improvement or
/// `opt.max_rounds` rounds. The best value, its looks, rounds.
fn search(
    g: &LookInputs,
    opt: &ReachOptions,
    seed: u64,
    start: &[Look],
    started: std::time::Instant,
) -> Option<(f64, Looks, usize)> {
    let Dims { m, n, p } = g.dims;
    let mut ls = LookSet::new(g)?;
    let mut cands = Vec::new();
    let mut rng = seed;
    ls.add_looks(start);
    ls.recreate(&mut rng, 0.0, &mut cands);
    // What must still fit after the last round: rebuilding the best sets and the trajectory
    // through them, whose centring costs about two full insertions (measured; the first
    // insertion is timed here); and each round is started only if the longest so far still ends
    // in time. Without this the search overran its deadline by ~10 % of a 0.3 s budget on a
    // slow machine, leaving the solver no time at all.
    let finish = 2.0 * started.elapsed().as_secs_f64();
    let mut longest_round = 0.0f64;
    let mut best = (ls.value, ls.looks.clone());
    let mut current = Snapshot::default();
    current.save(&ls);
    let (mut rounds, mut stale) = (0usize, 0usize);
    let (mut chain_best, mut chain_stale) = (best.0, 0usize);
    loop {
        if chain_stale >= opt.restart_after {
            ls.ruin(|_, _, _| true);
            let alpha = 0.3 * uniform(&mut rng);
            ls.recreate(&mut rng, alpha, &mut cands);
            current.save(&ls);
            (chain_best, chain_stale) = (ls.value, 0);
        }
        let elapsed = started.elapsed().as_secs_f64();
        if elapsed + longest_round + finish >= opt.max_seconds
            || stale >= opt.max_stale
            || rounds >= opt.max_rounds
            || n == 0
            || p < 2
        {
            break;
        }
        rounds += 1;
        stale += 1;
        chain_stale += 1;
        match next_u64(&mut rng) % 3 {
            0 => {
                // one camera's looks within a stretch of steps
                let i = (next_u64(&mut rng) % m as u64) as usize;
                let len = 3 + (next_u64(&mut rng) % (p as u64 / 2).max(1)) as usize;
                let k1 = (next_u64(&mut rng) % p as u64) as usize;
                ls.ruin(|ii, _, k| ii == i && k >= k1 && k < k1 + len);
            }
            1 => {
                // every look at a few objects
                let picks: Vec<usize> = (0..1 + next_u64(&mut rng) % 3)
                    .map(|_| (next_u64(&mut rng) % n as u64) as usize)
                    .collect();
                ls.ruin(|_, j, _| picks.contains(&j));
            }
            _ => {
                // a quarter of all looks
                ls.ruin(|_, _, _| next_u64(&mut rng) % 4 == 0);
            }
        }
        let alpha = 0.3 * uniform(&mut rng);
        ls.recreate(&mut rng, alpha, &mut cands);
        // the share falls over the time limit, or else over the round limit
        let progress = if opt.max_seconds.is_finite() && opt.max_seconds > 0.0 {
            Some(elapsed / opt.max_seconds)
        } else if opt.max_rounds < usize::MAX {
            Some(rounds as f64 / opt.max_rounds as f64)
        } else {
            None
        };
        let share = progress.map_or(0.0, |q| opt.threshold * (1.0 - q).max(0.0));
        longest_round = longest_round.max(started.elapsed().as_secs_f64() - elapsed);
        if ls.value >= current.value - share * best.0 - 1e-9 {
            current.save(&ls);
            if ls.value > chain_best + 1e-9 {
                (chain_best, chain_stale) = (ls.value, 0);
            }
            if ls.value > best.0 + 1e-9 {
                best = (ls.value, ls.looks.clone());
                stale = 0;
            }
        } else {
            ls.restore(&current);
        }
    }
    Some((best.0, best.1, rounds))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `$input`: a [`LookInputs`] of 8 objects spread over the view for `$p` steps (more to
    /// try than a few rounds of search), its arrays held in the caller's scope.
    macro_rules! spread_objects {
        ($input:ident, $p:expr) => {
            let objects: Vec<(f64, f64)> = (0..8)
                .map(|j| (0.4 * (j as f64 - 3.5), 0.1 * (j % 3) as f64))
                .collect();
            let (a, al, h, w, b, ini) = crate::greedy::tests::fixture(&objects, $p);
            let g = crate::greedy::tests::input(&a, &al, &h, &w, &b, &ini, objects.len(), $p);
            let $input = g.looks;
        };
    }

    #[test]
    fn a_start_is_made_where_it_fits_and_skipped_where_it_does_not() {
        let p = 20;
        spread_objects!(input, p);
        let mut rng = 7u64;
        let mut cands = Vec::new();
        let mut built = LookSet::new(&input).expect("feasible");
        built.recreate(&mut rng, 0.3, &mut cands);
        assert!(built.value > 0.0);
        let mut start: Vec<Look> = built
            .looks
            .iter()
            .enumerate()
            .flat_map(|(i, l)| l.iter().map(move |&(j, k)| (i, j, k)))
            .collect();
        // out of range and repeated looks: skipped
        start.insert(0, (9, 0, 0));
        start.push((0, 99, 3));
        start.push(start[1]);
        let mut again = LookSet::new(&input).expect("feasible");
        again.add_looks(&start);
        assert!((again.value - built.value).abs() < 1e-9);
        assert_eq!(again.looks, built.looks);
    }

    #[test]
    fn a_round_limit_bounds_the_work_and_makes_the_result_reproducible() {
        // many objects spread over the view: every search has more to try than 9 rounds
        let p = 20;
        spread_objects!(input, p);
        let opt = ReachOptions {
            seed: 3,
            max_seconds: f64::INFINITY,
            max_stale: usize::MAX,
            max_rounds: 9,
            threads: 2,
            restart_after: 4,
            threshold: 0.1,
        };
        let first = reach_best(&input, &opt, &[]).expect("feasible");
        let again = reach_best(&input, &opt, &[]).expect("feasible");
        assert_eq!(first.rounds, 18, "9 rounds in each of 2 searches");
        assert_eq!(first.accels, again.accels);
        assert_eq!(first.value, again.value);
        let longer = reach_best(
            &input,
            &ReachOptions {
                max_rounds: 40,
                ..opt
            },
            &[],
        )
        .expect("feasible");
        assert_eq!(longer.rounds, 80);
        assert!(
            longer.value >= first.value - 1e-12,
            "more rounds never lose: the best is kept"
        );
    }

    #[test]
    fn a_batch_gives_each_problem_what_it_gets_alone_whatever_the_workers_and_the_order() {
        spread_objects!(short, 10);
        spread_objects!(medium, 20);
        spread_objects!(long, 30);
        let opt = |seed, threads| ReachOptions {
            seed,
            max_seconds: f64::INFINITY,
            max_stale: usize::MAX,
            max_rounds: 7,
            threads,
            restart_after: 4,
            threshold: 0.1,
        };
        let start: Vec<Look> = vec![(0, 2, 3), (1, 5, 6)];
        let cases = [
            (short, opt(1, 1), vec![]),
            (medium, opt(2, 2), start.clone()),
            (long, opt(3, 3), vec![]),
            (medium, opt(4, 1), start),
        ];
        let alone: Vec<ReachResult> = cases
            .iter()
            .map(|(g, o, st)| reach_best(g, o, st).expect("feasible"))
            .collect();
        for workers in [1, 2, 3] {
            for reversed in [false, true] {
                let mut order: Vec<usize> = (0..cases.len()).collect();
                if reversed {
                    order.reverse();
                }
                let problems: Vec<ReachProblem> = order
                    .iter()
                    .map(|&c| ReachProblem {
                        inputs: cases[c].0,
                        options: cases[c].1,
                        start: cases[c].2.clone(),
                    })
                    .collect();
                let got = reach_best_batch(&problems, workers, f64::INFINITY);
                for (r, &c) in got.iter().zip(&order) {
                    let r = r.as_ref().expect("feasible");
                    assert_eq!(r.accels, alone[c].accels, "problem {c}, {workers} workers");
                    assert_eq!(r.value, alone[c].value);
                    assert_eq!(r.rounds, 7 * cases[c].1.threads);
                }
            }
        }
        // past the deadline every search still makes its greedy insertion, and no round
        let late = reach_best_batch(
            &[ReachProblem {
                inputs: long,
                options: ReachOptions {
                    max_seconds: 10.0,
                    max_rounds: usize::MAX,
                    ..opt(5, 2)
                },
                start: vec![],
            }],
            2,
            0.0,
        );
        let late = late[0].as_ref().expect("feasible");
        assert!(late.value > 0.0);
        assert_eq!(late.rounds, 0);
    }

    /// Every window of `sets`, those not known yet computed.
    fn all_windows(sets: &mut AxisSets) -> Vec<[f64; 2]> {
        let mut s = Scratch::default();
        (0..sets.window.len())
            .map(|k| sets.window_at(k, &mut s))
            .collect()
    }

    /// The sets `ls` holds for camera i, computed from scratch (every window with them).
    fn fresh_sets(ls: &mut LookSet, i: usize) -> [AxisSets; 2] {
        let mut out = [AxisSets::default(), AxisSets::default()];
        ls.sets_cx[i] = [Vec::new(), Vec::new()];
        let kept = std::mem::take(&mut ls.sets[i]);
        assert!(ls.recompute(i), "the looks held are feasible");
        std::mem::swap(&mut out, &mut ls.sets[i]);
        ls.sets[i] = kept;
        assert!(out.iter().all(|s| s.window.len() == ls.g.dims.p));
        out
    }

    #[test]
    fn sets_updated_step_by_step_and_restored_are_the_sets_computed_afresh() {
        let p = 20;
        spread_objects!(input, p);
        let mut ls = LookSet::new(&input).expect("feasible");
        let (mut rng, mut cands) = (7u64, Vec::new());
        ls.recreate(&mut rng, 0.3, &mut cands);
        let mut snap = Snapshot::default();
        snap.save(&ls);
        let mut compared = 0;
        for round in 0..40 {
            let k1 = (next_u64(&mut rng) % p as u64) as usize;
            ls.ruin(|_, j, k| (j + round) % 3 == 0 || (k >= k1 && k < k1 + 4));
            ls.recreate(&mut rng, 0.3, &mut cands);
            for i in 0..ls.looks.len() {
                let fresh = fresh_sets(&mut ls, i);
                for axis in 0..2 {
                    assert!(fresh[axis].window_known.iter().all(|&known| known));
                    assert_eq!(
                        all_windows(&mut ls.sets[i][axis]),
                        fresh[axis].window,
                        "round {round}, camera {i}, axis {axis}"
                    );
                    let (got, want) = (&ls.sets[i][axis], &fresh[axis]);
                    assert_eq!(got.fwd, want.fwd);
                    assert_eq!(got.bwd, want.bwd);
                    compared += 1;
                }
            }
            if round % 2 == 0 {
                // back to the snapshot, as a rejected round is: the same value and looks as
                // rebuilding them from the looks alone
                ls.restore(&snap);
                let mut rebuilt = LookSet::new(&input).expect("feasible");
                rebuilt.restore_looks(&snap.looks);
                assert_eq!(ls.looks, rebuilt.looks);
                assert!((ls.value - rebuilt.value).abs() < 1e-9);
                for i in 0..ls.looks.len() {
                    for axis in 0..2 {
                        assert_eq!(
                            all_windows(&mut ls.sets[i][axis]),
                            all_windows(&mut rebuilt.sets[i][axis])
                        );
                    }
                }
            } else {
                snap.save(&ls);
            }
        }
        assert_eq!(compared, 40 * 2 * ls.looks.len());
        assert!(
            !snap.looks.iter().all(|l| l.is_empty()),
            "the test adds looks"
        );
    }

    fn axis() -> AxisModel {
        AxisModel {
            dt: 0.02,
            x: [-3.0, 3.0],
            v: [-2.0, 2.0],
            a: [-10.0, 10.0],
            x0: 0.0,
            v0: 0.0,
            a0: 0.0,
        }
    }

    fn free(p: usize) -> Vec<[f64; 2]> {
        let mut cx = vec![[-3.0, 3.0]; p];
        cx[0] = [f64::NEG_INFINITY, f64::INFINITY];
        cx
    }

    /// The middle of every constrained step's interval (step 0 and the free ones: None).
    fn centres_of(cx: &[[f64; 2]]) -> Vec<Option<f64>> {
        cx.iter()
            .enumerate()
            .map(|(k, c)| (k > 0 && c[1] - c[0] < 5.9).then(|| 0.5 * (c[0] + c[1])))
            .collect()
    }

    fn simulate(ax: &AxisModel, acc: &[f64]) -> (Vec<f64>, Vec<f64>) {
        let (mut x, mut v) = (vec![ax.x0], vec![ax.v0]);
        for &a in &acc[..acc.len() - 1] {
            let q = ax.forward([*x.last().unwrap(), *v.last().unwrap()], a);
            x.push(q[0]);
            v.push(q[1]);
        }
        (x, v)
    }

    #[test]
    fn windows_without_looks_are_the_bang_bang_reach() {
        let ax = axis();
        let p = 10;
        let mut sets = AxisSets::default();
        assert!(compute_axis(
            &ax,
            &free(p),
            &mut sets,
            &mut Scratch::default()
        ));
        // from rest with a fixed zero first acceleration: k steps reach ±10·dt²·(k−1)²/2
        for k in 1..p {
            let reach = 0.5 * 10.0 * 0.02f64.powi(2) * ((k - 1) as f64).powi(2);
            let w = sets.window[k];
            assert!(
                (w[1] - reach).abs() < 1e-12 && (w[0] + reach).abs() < 1e-12,
                "{k}: {w:?}"
            );
        }
    }

    #[test]
    fn a_trajectory_through_the_sets_meets_every_constraint() {
        let ax = axis();
        let p = 30;
        let mut cx = free(p);
        cx[10] = [0.05, 0.06];
        cx[25] = [-0.1, -0.09];
        let mut sets = AxisSets::default();
        let mut s = Scratch::default();
        assert!(compute_axis(&ax, &cx, &mut sets, &mut s));
        let acc = extract_axis(&ax, &sets, &centres_of(&cx), &mut s);
        let (x, v) = simulate(&ax, &acc);
        assert_eq!(acc[0], 0.0);
        // the first look's centre is within reach: the trajectory aims at it and gets there
        assert!((x[10] - 0.055).abs() < 1e-9, "{}", x[10]);
        for k in 0..p {
            assert!(acc[k].abs() <= 10.0 + 1e-12);
            assert!(v[k].abs() <= 2.0 + 1e-9);
            assert!(
                x[k] >= cx[k][0] - 1e-9 && x[k] <= cx[k][1] + 1e-9,
                "{k}: {}",
                x[k]
            );
        }
    }

    use proptest::prelude::*;

    fn axis_from(x0: f64, v0: f64, a0: f64) -> AxisModel {
        AxisModel {
            x0,
            v0,
            a0,
            ..axis()
        }
    }

    proptest! {
        // Many random look sets of the second test are infeasible by design (looks placed beyond
        // the reach as well as within it) and are rejected: proptest's default budget of 1024
        // rejects for 256 cases can run out (248 cases kept). A larger budget keeps the cases and
        // the test's power; it grows with the cases (64 rejects each, 16 384 at the default 256), so runs with many
        // more cases (PROPTEST_CASES) do not run out of it either.
        #![proptest_config({
            let base = crate::fuzz::suite_config();
            ProptestConfig { max_global_rejects: 64 * base.cases, ..base }
        })]

        /// Intervals around an actual trajectory's angles never make the sets empty, and every
        /// window holds that trajectory's angle: the sets lose no trajectory.
        #[test]
        fn intervals_around_a_trajectory_keep_it(
            acc in proptest::collection::vec(-10.0f64..10.0, 20),
            v0 in -1.0f64..1.0,
            looks in proptest::collection::vec((1usize..20, 1e-4f64..0.05, 0.0f64..1.0), 1..6),
        ) {
            let ax = axis_from(0.1, v0, acc[0]);
            let (x, v) = simulate(&ax, &acc);
            prop_assume!(v.iter().all(|v| v.abs() <= 2.0) && x.iter().all(|x| x.abs() <= 3.0));
            let mut cx = free(20);
            for &(k, half, shift) in &looks {
                let (lo, hi) = (x[k] - half * shift, x[k] + half * (1.0 - shift));
                cx[k] = [cx[k][0].max(lo), cx[k][1].min(hi)];
            }
            let mut sets = AxisSets::default();
            prop_assert!(compute_axis(&ax, &cx, &mut sets, &mut Scratch::default()));
            for k in 0..20 {
                let w = sets.window[k];
                prop_assert!(w[0] - 1e-9 <= x[k] && x[k] <= w[1] + 1e-9, "{k}: {} not in {w:?}", x[k]);
            }
        }

        /// Whenever the sets say a look set can be made, the trajectory through them makes it;
        /// and a window's ends are tight: an interval at one end stays feasible, one just
        /// beyond it does not.
        #[test]
        fn feasible_sets_give_a_trajectory_and_tight_windows(
            v0 in -2.0f64..2.0,
            a0 in -10.0f64..10.0,
            looks in proptest::collection::vec((1usize..25, -1.0f64..1.0, 1e-3f64..0.05), 1..5),
            probe in 1usize..25,
        ) {
            let ax = axis_from(0.0, v0, a0);
            let p = 25;
            let mut cx = free(p);
            for &(k, u, half) in &looks {
                // about the drift, within (|u| < 2/3) or beyond 1.5 times the reach
                let centre = v0 * 0.02 * k as f64 + u * 0.003 * (k * k) as f64;
                cx[k] = [cx[k][0].max(centre - half), cx[k][1].min(centre + half)];
            }
            prop_assume!(cx.iter().all(|c| c[0] <= c[1]));
            let mut sets = AxisSets::default();
            let mut s = Scratch::default();
            prop_assume!(compute_axis(&ax, &cx, &mut sets, &mut s));
            let acc = extract_axis(&ax, &sets, &centres_of(&cx), &mut s);
            let (x, v) = simulate(&ax, &acc);
            prop_assert_eq!(acc[0], a0);
            for k in 0..p {
                prop_assert!(acc[k].abs() <= 10.0 + 1e-12);
                prop_assert!(k == 0 || v[k].abs() <= 2.0 + 1e-9);
                prop_assert!(x[k] >= cx[k][0] - 1e-9 && x[k] <= cx[k][1] + 1e-9, "{k}: {}", x[k]);
            }
            let w = sets.window[probe];
            for (end, inside, outside) in [(w[1], [w[1] - 1e-9, w[1]], [w[1] + 1e-6, w[1] + 1.0]),
                                           (w[0], [w[0], w[0] + 1e-9], [w[0] - 1.0, w[0] - 1e-6])] {
                let mut tight = cx.clone();
                tight[probe] = [tight[probe][0].max(inside[0]), tight[probe][1].min(inside[1])];
                prop_assert!(compute_axis(&ax, &tight, &mut AxisSets::default(), &mut s), "end {end}");
                let mut beyond = cx.clone();
                beyond[probe] = [beyond[probe][0].max(outside[0]), beyond[probe][1].min(outside[1])];
                prop_assert!(!compute_axis(&ax, &beyond, &mut AxisSets::default(), &mut s), "past {end}");
            }
        }
    }

    /// Whether two families of sets are the same to the bit.
    fn same_sets(a: &[Vec<Pt>], b: &[Vec<Pt>]) -> bool {
        a.len() == b.len() && a.iter().zip(b).all(|(x, y)| same_set(x, y))
    }

    proptest! {
        #![proptest_config(crate::fuzz::suite_config())]

        /// Sets updated from those of other constraints (a few steps changed at a time, the
        /// changes binding or not, tightening or loosening, feasible or not) are the sets
        /// computed afresh, to the bit, every window with them, as `recompute` uses them: after
        /// a failure the next computation starts afresh. The forward sets that the centring's
        /// feasibility tests keep across the same sequence give the same answers as well.
        #[test]
        fn sets_updated_from_other_constraints_are_the_sets_computed_afresh(
            v0 in -2.0f64..2.0,
            steps in proptest::collection::vec(
                proptest::collection::vec((1usize..16, -1.5f64..1.5, 1e-3f64..0.3, any::<bool>()), 1..4),
                2..8,
            ),
        ) {
            let (ax, p) = (axis_from(0.0, v0, 0.0), 16);
            let mut s = Scratch::default();
            let (mut cx, mut held): (Vec<[f64; 2]>, Option<Vec<[f64; 2]>>) = (free(p), None);
            let mut sets = AxisSets::default();
            let mut forward = ForwardSets::default();
            for change in &steps {
                for &(k, u, half, drop) in change {
                    // about the drift, within (|u| < 2/3) or beyond the reach; or no look
                    let centre = v0 * 0.02 * k as f64 + u * 0.003 * (k * k) as f64;
                    cx[k] = if drop { [-3.0, 3.0] } else { [centre - half, centre + half] };
                }
                let ok = match &held {
                    Some(old) => update_axis(&ax, &cx, Some(old), &mut sets, &mut s),
                    None => compute_axis(&ax, &cx, &mut sets, &mut s),
                };
                let mut fresh = AxisSets::default();
                let fresh_ok = compute_axis(&ax, &cx, &mut fresh, &mut s);
                prop_assert_eq!(ok, fresh_ok);
                prop_assert_eq!(forward_feasible(&ax, &cx, &mut forward, &mut s), fresh_ok);
                if ok {
                    prop_assert!(same_sets(&sets.fwd, &fresh.fwd));
                    prop_assert!(same_sets(&sets.bwd, &fresh.bwd));
                    let (got, want) = (all_windows(&mut sets), fresh.window);
                    prop_assert!(got.iter().zip(&want).all(|(a, b)| same_bits(*a, *b)));
                    held = Some(cx.clone());
                } else {
                    held = None;
                }
            }
        }
    }

    #[test]
    fn a_look_beyond_the_reach_is_infeasible() {
        let ax = axis();
        let p = 10;
        let mut cx = free(p);
        let reach = 0.5 * 10.0 * 0.02f64.powi(2) * 64.0; // step 9
        cx[9] = [reach + 1e-6, reach + 0.1];
        let mut sets = AxisSets::default();
        assert!(!compute_axis(&ax, &cx, &mut sets, &mut Scratch::default()));
        cx[9] = [reach - 1e-6, reach + 0.1];
        assert!(compute_axis(&ax, &cx, &mut sets, &mut Scratch::default()));
    }
}
