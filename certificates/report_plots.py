"""Figures of a certificate report: simulations a user would rather look at than read.

Everything drawn here is *sampled evidence* (a few integrated trajectories), never
part of a proof. Two sources:

- DMP composition specs: the built `DMPSystem` integrated with `dmp.integrate.rollout`
  from its own initial state and from perturbed ones (``dataclasses.replace`` on x0);
- general-system specs: `System.function()` integrated with `scipy.integrate.solve_ivp`
  from initial conditions sampled inside the certified box.

Each public function returns a list of `Figure` (PNG bytes and a caption that says
exactly what is plotted).
"""

from __future__ import annotations

import dataclasses
import io
import math
from dataclasses import dataclass

import matplotlib

matplotlib.use("Agg")  # files only; never needs a display
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

N_PERTURBED = 6  # perturbed initial conditions per report (enough to see convergence)
MAX_STEPS = 20_000  # rollout steps per trajectory for plotting
NOMINAL = "black"
FLOOR = 1e-9  # distances below this are integration error: not drawn
DECADES = 13  # most decades the distance plot spans before the envelope is clipped
PERTURBED = plt.get_cmap("viridis")(np.linspace(0.1, 0.85, N_PERTURBED))


@dataclass(frozen=True)
class Figure:
    """One rendered figure: `name` (file stem), `title`, `caption`, `png` (bytes)."""

    name: str
    title: str
    caption: str
    png: bytes


def _png(fig) -> bytes:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=100)
    plt.close(fig)
    return buf.getvalue()


def _tick(progress, done, total, message):
    if progress is not None:
        progress(done, total, message)


# ------------------------------------------------------------------ the envelope plot


def envelope_figure(t, dists, rate, cond, *, what, title="distance against the certified "
                    "envelope") -> Figure:
    """Measured distances d_i(t)/d_i(0) against sqrt(cond M) exp(-rate t), log scale.

    Parameters
    ----------
    t : ndarray, shape (T,)
    dists : list of ndarray, each shape (T,)
        Measured distances (NaN where not defined, e.g. after leaving the region).
    rate : float or None
        Certified rate (None: not certified, no envelope).
    cond : float or None
        cond(M) of the certificate (None: not stated; only exp(-rate t) is drawn).
    what : str
        What the distance is, for the caption.
    """
    fig, ax = plt.subplots(figsize=(8, 4.6))
    ratios = []
    for i, d in enumerate(dists):
        d0 = d[0]
        if not (np.isfinite(d0) and d0 > 0):
            continue
        # below FLOOR the curves show integration error, not the dynamics
        r = np.where(d > FLOOR, d / d0, np.nan)
        ratios.append(r)
        ax.semilogy(t, np.where(r > 0, r, np.nan), color=PERTURBED[i % len(PERTURBED)], lw=1.6,
                    label="measured" if i == 0 else None)
    finite = np.concatenate([r[np.isfinite(r) & (r > 0)] for r in ratios]) if ratios else \
        np.array([1.0])
    top_measured = float(finite.max()) if finite.size else 1.0
    floor = max(float(finite.min()) if finite.size else 1e-12, 1e-14)
    if rate is not None:
        decay = np.exp(-rate * t)
        ax.semilogy(t, decay, color="0.45", ls="--", lw=1.2,
                    label=f"exp(-{rate:.4g} t): the rate alone (no overshoot factor, not a bound)")
        if cond is not None and math.isfinite(cond):
            over = math.sqrt(cond)
            ax.semilogy(t, over * decay, color="tab:red", lw=2.2,
                        label=f"certified envelope sqrt(cond M) exp(-{rate:.4g} t)")
    env_top = math.sqrt(cond) if (rate is not None and cond is not None and math.isfinite(cond)) \
        else 1.0
    bottom = max(floor / 3, 1e-14)
    # a log axis shows the whole envelope above the measured curves while it spans at most
    # DECADES decades; beyond that the measured curves would be squeezed: clip and say so
    top = max(3.0, 5.0 * top_measured, 3.0 * env_top)
    if top > bottom * 10.0**DECADES:
        top = max(10.0 * top_measured, bottom * 10.0**DECADES)
    clipped = env_top > top
    if clipped:
        ax.annotate(f"certified envelope starts at {env_top:.2g}\n(above the top of this plot: "
                    "clipped)", xy=(0.98, 0.97), xycoords="axes fraction", ha="right", va="top",
                    color="tab:red", fontsize=9,
                    bbox={"boxstyle": "round", "fc": "white", "ec": "tab:red"})
    ax.set_ylim(bottom, top)
    ax.set_xlabel("t [s]")
    ax.set_ylabel("d(t) / d(0)")
    ax.set_title(title)
    ax.grid(True, which="both", alpha=0.25)
    ax.legend(loc="lower left", fontsize=8)
    fig.tight_layout()
    caption = (f"Plotted: {what}, each divided by its initial value, on a log scale "
               f"(distances below {FLOOR:g}, the integration accuracy, are not drawn). "
               f"Largest measured ratio {top_measured:.3g}.")
    if rate is None:
        caption += " Not certified: no envelope is drawn."
    elif cond is None or not math.isfinite(cond):
        caption += (" The certificate states no cond(M) (state-dependent metric): only the "
                    "rate line is drawn, which is not a bound without the overshoot factor.")
    else:
        caption += (f" Certified: d(t) <= sqrt(cond M) exp(-lambda t) d(0) with "
                    f"cond(M) = {cond:.3g}, sqrt = {math.sqrt(cond):.3g}, lambda = {rate:.4g}.")
        if env_top > 100.0 * top_measured:
            caption += (f" The envelope is {env_top / top_measured:.2g} times above the largest "
                        "measured ratio: the composed cond(M) is very conservative.")
        if clipped:
            caption += " It is clipped at the top of the plot."
    rates = [_measured_rate(t, r) for r in ratios]
    rates = [r for r in rates if r is not None]
    if rates:
        caption += f" Slowest measured mean decay rate: {min(rates):.3g}."
    return Figure("distance", title, caption, _png(fig))


def _measured_rate(t, ratio) -> float | None:
    """-log(d(T)/d(0))/T at the last time where the ratio is finite and above noise."""
    ok = np.isfinite(ratio)
    if not ok.any():
        return None
    k = int(np.nonzero(ok)[0][-1])
    return None if t[k] <= 0 else float(-math.log(ratio[k]) / t[k])


# ------------------------------------------------------------------ DMP compositions


def dmp_figures(spec_path, tree_nodes, rate, cond, progress=None) -> tuple[list[Figure], list]:
    """Figures of a DMP composition spec.

    Parameters
    ----------
    spec_path : path of the composition spec.
    tree_nodes : list of dict
        Every certificate node (JSON form) of the certificate, to find the proven
        annulus of each rhythmic leaf.
    rate, cond : float or None
        Certified rate and cond(M) of the top node.

    Returns
    -------
    (figures, notes) : list of Figure, list of str
    """
    from certificates.spec import load_dmp_spec
    from dmp.compose import build
    from dmp.integrate import default_duration, rollout

    spec = load_dmp_spec(spec_path)
    plan = spec.plan if spec.orientation is None else spec.plan.chart_node()
    dsys = build(plan)
    t_end = spec.t_end or default_duration(plan)
    dt = max(spec.dt, t_end / MAX_STEPS)
    total = N_PERTURBED + 1
    _tick(progress, 0, total, "rollout")
    nominal = rollout(dsys, dt, t_end)
    runs = []
    rng = np.random.default_rng(0)
    extent = float(np.ptp(nominal.y, axis=0).max())
    x0s = perturbed_dmp_states(dsys, tree_nodes, rng, extent=extent)
    for i, x0 in enumerate(x0s):
        _tick(progress, i + 1, total, "perturbed rollouts")
        runs.append(rollout(dataclasses.replace(dsys, x0=x0), dt, t_end))
    _tick(progress, total, total, "figures")
    rhythmic = [lf for lf in dsys.leaves if lf[1].primitive.kind == "rhythmic"]
    if spec.orientation is None:
        figs = [movement_figure(nominal), perturbed_figure(nominal, runs)]
    else:  # issue #16: read as orientations; the perturbations act on the chart
        figs = [orientation_movement_figure(spec, nominal, tree_nodes),
                perturbed_figure(nominal, runs)]
    what = ("the Euclidean distance of the full state (y, z and every canonical state) of each "
            "perturbed rollout from the nominal rollout")
    if rhythmic:
        what += (" (oscillators are perturbed in radius only, at the nominal phase angle: "
                 "their angle advances at 1/tau whatever the radius, so this distance is "
                 "the transverse one; phase shifts are neutral and not plotted)")
    dists = [np.linalg.norm(r.x - nominal.x, axis=1) for r in runs]
    figs.append(envelope_figure(nominal.t, dists, rate, cond, what=what))
    if rhythmic:
        figs.append(oscillator_figure(nominal, runs, rhythmic, _annuli(tree_nodes)))
    notes = [f"Rollouts: RK4, dt = {dt:g} s, t_end = {t_end:g} s, "
             f"{'compiled C' if nominal.compiled else 'CasADi virtual machine'}; "
             f"{len(runs)} perturbed initial states (seed 0)."]
    return figs, notes


def _annuli(tree_nodes) -> dict:
    out = {}
    for node in tree_nodes:
        reg = node.get("region") or {}
        label = (node.get("extra") or {}).get("label")
        if label and isinstance(reg, dict) and "annulus" in reg:
            out[label] = tuple(float(v) for v in reg["annulus"])
    return out


def perturbed_dmp_states(dsys, tree_nodes, rng, extent: float = 1.0) -> list[np.ndarray]:
    """Initial states around ``dsys.x0`` inside the certified regions, shape (n_states,) each.

    (y, z): the transformation system is certified on all of R^n, so y moves by up
    to 10 % of the movement's `extent` and z by up to 10 % of extent * tau * 5 (a
    velocity of half the extent per second). Discrete phases: s in [0.85, 1]
    (inside [0, 1]; a larger shift of s re-times the whole letter). Oscillators:
    the radius is rescaled to a value inside the proven annulus, the angle kept.
    """
    n = dsys.n_dims
    extent = max(extent, 1e-3)
    annuli = _annuli(tree_nodes)
    out = []
    for _ in range(N_PERTURBED):
        x0 = dsys.x0.astype(float).copy()
        x0[:n] += 0.1 * extent * rng.uniform(-1, 1, n)
        x0[n:2 * n] += 0.5 * extent * dsys.tau * rng.uniform(-1, 1, n)
        for label, leaf, sl, _start in dsys.leaves:
            prim = leaf.primitive
            if prim.kind == "discrete":
                x0[sl] = rng.uniform(0.85, 1.0) if x0[sl][0] >= 0.85 else x0[sl]
            else:
                r_in, r_out = annuli.get(label, (0.8 * prim.gamma, 1.5 * prim.gamma))
                r = math.hypot(*x0[sl])
                if r > 0:
                    target = rng.uniform(r_in + 0.05 * (r_out - r_in), r_out - 0.05 *
                                         (r_out - r_in))
                    x0[sl] = x0[sl] * (target / r)
        out.append(x0)
    return out


def movement_figure(traj) -> Figure:
    """The nominal movement: path (start circle, end diamond) and positions over time."""
    from dmp.plot import plot_trajectory

    fig, (a, b) = plt.subplots(1, 2, figsize=(11, 4.6))
    from dmp.io import dim_names

    plot_trajectory(a, traj, color="tab:blue", label="rollout")
    dims = dim_names(traj)
    a.set_title("rolled-out movement" + (f" (projection on {dims[0]}, {dims[1]})"
                                         if len(dims) > 2 else ""))
    a.legend(handles=_marker_legend(), loc="best", fontsize=8)
    for i in range(traj.y.shape[1]):
        b.plot(traj.t, traj.y[:, i], lw=1.6, label=dims[i])
    b.set_xlabel("t [s]")
    b.set_title("positions over time")
    b.legend(loc="best", fontsize=8)
    b.grid(True, alpha=0.25)
    fig.tight_layout()
    return Figure("movement", "rolled-out movement",
                  "The certified composition rolled out from its own initial state: the path "
                  "(start: circle, end of the rollout: diamond) and each position coordinate "
                  "over time.", _png(fig))


def orientation_movement_figure(spec, nominal, tree_nodes) -> Figure:
    """An orientation or pose plan's nominal movement on SO(3): the rotation vector to the
    chart centre and its angle against the certified ball, the body frames along the way,
    and a pose's positions."""
    from dmp.orientation import on_so3
    from dmp.plot_orientation import orientation_figure

    radius = None
    root = tree_nodes[0] if tree_nodes else {}
    so3 = (root.get("region") or {}).get("so3") if isinstance(root, dict) else None
    if isinstance(so3, dict) and isinstance(so3.get("geodesic_radius"), int | float):
        radius = float(so3["geodesic_radius"])
    traj = on_so3(spec.plan, nominal.t, nominal.y, nominal.yd)
    fig = orientation_figure(traj, title="rolled-out " + ("pose" if traj.p is not None
                                                          else "orientation"), radius=radius)
    return Figure("movement", "rolled-out movement on SO(3)",
                  "The certified plan rolled out from its own initial state. Left: the "
                  "rotation vector v = Log(R R_c^T) to the chart centre R_c (axis times "
                  "angle, rad) and its norm, the geodesic angle to R_c, below the certified "
                  "ball's radius (dashed): the proof says the angle never reaches it. "
                  "Middle: the body frame (x red, y green, z blue) at evenly spaced times" +
                  (" on the tool path. Right: the positions." if traj.p is not None else
                   ", placed along a line by time."), _png(fig))


def _marker_legend():
    from matplotlib.lines import Line2D

    return [Line2D([], [], color="tab:blue", lw=2, label="rollout"),
            Line2D([], [], ls="", marker="o", mfc="tab:blue", mec="k", label="start"),
            Line2D([], [], ls="", marker="D", mfc="tab:blue", mec="k", label="goal / end")]


def perturbed_figure(nominal, runs) -> Figure:
    """Perturbed rollouts converging to the nominal one (path and |y - y_nominal| over t)."""
    fig, (a, b) = plt.subplots(1, 2, figsize=(11, 4.6))
    two_d = nominal.y.shape[1] >= 2
    for i, r in enumerate(runs):
        c = PERTURBED[i % len(PERTURBED)]
        if two_d:
            a.plot(r.y[:, 0], r.y[:, 1], color=c, lw=1.1, zorder=2)
            a.plot(*r.y[0, :2], "o", color=c, mec="k", ms=6)
        else:
            a.plot(r.t, r.y[:, 0], color=c, lw=1.1)
        b.plot(r.t, np.linalg.norm(r.y - nominal.y, axis=1), color=c, lw=1.3)
    if two_d:
        a.plot(nominal.y[:, 0], nominal.y[:, 1], color=NOMINAL, lw=3, label="nominal",
               zorder=1, alpha=0.8)
        a.plot(*nominal.y[0, :2], "o", color=NOMINAL, mec="k", ms=8)
        a.plot(*nominal.y[-1, :2], "D", color=NOMINAL, mec="k", ms=8)
        a.set_aspect("equal", adjustable="datalim")
        from dmp.io import dim_names

        a.set_xlabel(dim_names(nominal)[0])
        a.set_ylabel(dim_names(nominal)[1])
    else:
        a.plot(nominal.t, nominal.y[:, 0], color=NOMINAL, lw=2.2, label="nominal")
        a.set_xlabel("t [s]")
        a.set_ylabel("y")
    a.set_title("perturbed initial states (circles) converge")
    a.legend(loc="best", fontsize=8)
    b.set_xlabel("t [s]")
    b.set_ylabel("|y(t) - y_nominal(t)|")
    b.set_title("position distance to the nominal rollout")
    b.grid(True, alpha=0.25)
    fig.tight_layout()
    return Figure("perturbed", "perturbed initial conditions",
                  f"{len(runs)} rollouts from perturbed initial states (position, velocity and "
                  "canonical states, all inside their certified regions) and the nominal "
                  "rollout (black); right: Euclidean position distance to the nominal.",
                  _png(fig))


def oscillator_figure(nominal, runs, rhythmic, annuli) -> Figure:
    """Phase portrait of each rhythmic leaf: oscillator states, annulus and limit cycle."""
    k = min(len(rhythmic), 3)
    fig, axes = plt.subplots(1, k, figsize=(4.8 * k, 4.6), squeeze=False)
    th = np.linspace(0, 2 * math.pi, 400)
    for ax, (label, leaf, sl, _start) in zip(axes[0], rhythmic[:k], strict=False):
        g = leaf.primitive.gamma
        r_in, r_out = annuli.get(label, (0.8 * g, 1.5 * g))
        ring = np.concatenate([r_out * np.exp(1j * th), r_in * np.exp(-1j * th)])
        ax.fill(ring.real, ring.imag, color="tab:green", alpha=0.12,
                label=f"certified annulus [{r_in:.3g}, {r_out:.3g}]")
        for i, r in enumerate(runs):
            c = PERTURBED[i % len(PERTURBED)]
            ax.plot(r.x[:, sl][:, 0], r.x[:, sl][:, 1], color=c, lw=0.9)
            ax.plot(*r.x[0, sl], "o", color=c, mec="k", ms=5)
        ax.plot(g * np.cos(th), g * np.sin(th), color="tab:red", lw=2.4,
                label=f"limit cycle r = gamma = {g:g}")
        ax.plot(*nominal.x[0, sl], "o", color=NOMINAL, mec="k", ms=7)
        ax.set_aspect("equal")
        ax.set_xlabel(f"{label}.x1")
        ax.set_ylabel(f"{label}.x2")
        ax.set_title(f"oscillator {label}")
        ax.legend(loc="upper right", fontsize=7)
    fig.tight_layout()
    more = f" (first {k} of {len(rhythmic)} shown)" if len(rhythmic) > k else ""
    return Figure("oscillators", "phase portrait of the rhythmic parts",
                  "Oscillator (canonical) states of each rhythmic leaf" + more + ": the "
                  "perturbed starts (circles, radii inside the certified annulus, green) spiral "
                  "onto the limit cycle (red); the nominal start (black) is on it.", _png(fig))


# ------------------------------------------------------------------ general systems


def general_figures(problem, rate, cond, progress=None) -> tuple[list[Figure], list]:
    """Figures of a general-system spec: sampled trajectories, distances, portrait.

    Parameters
    ----------
    problem : certificates.general.GeneralProblem
    rate, cond : float or None
        Certified rate and cond(M) (None when not certified / not stated).

    Returns
    -------
    (figures, notes)
    """
    box = problem.region
    lo, hi = np.asarray(box.lower, float), np.asarray(box.upper, float)
    t0 = problem.t_range[0] if problem.t_range else 0.0
    horizon = float(np.clip(5.0 / rate, 2.0, 60.0)) if rate else 20.0
    if problem.t_range:
        horizon = min(horizon, problem.t_range[1] - t0) if math.isfinite(problem.t_range[1]) \
            else horizon
    t = t0 + np.linspace(0.0, horizon, 600)
    rng = np.random.default_rng(0)
    centre = (lo + hi) / 2
    starts = [centre] + [lo + (hi - lo) * rng.uniform(0.05, 0.95, lo.size)
                         for _ in range(N_PERTURBED)]
    transverse = problem.property == "transverse_contraction"
    total = len(starts) + (1 if transverse else 0)
    f = problem.system.function()
    trajs = []
    for i, x0 in enumerate(starts):
        _tick(progress, i, total, "trajectories")
        trajs.append(integrate_system(f, x0, t))
    notes = [f"Trajectories: scipy solve_ivp (RK45, rtol 1e-9), {len(starts) - 1} initial "
             f"conditions sampled uniformly inside the certified box (seed 0) and the box "
             f"centre, t in [{t[0]:g}, {t[-1]:g}]."]
    inside = [_inside(X, lo, hi, box.periodic) for X in trajs]
    left = sum(1 for m in inside[1:] if not m.all())
    if left:
        notes.append(f"{left} of {len(trajs) - 1} sampled trajectories left the certified box; "
                     "their distances are drawn only while they are inside it (the "
                     "certificate says nothing outside).")
    cycle = None
    if transverse:
        _tick(progress, len(starts), total, "limit cycle")
        cycle = limit_cycle(f, centre, t0, horizon, lo, hi, box.periodic)
        dists = [_mask(_distance_to_set(X, cycle, lo, hi, box.periodic), m)
                 for X, m in zip(trajs[1:], inside[1:], strict=True)]
        what = ("the distance of each sampled trajectory to the attracting orbit (the limit "
                "cycle, found by integrating from the box centre until it settles): the "
                "transverse distance, since transverse contraction says nothing about the "
                "phase along the orbit")
    else:
        both = [m & inside[0] for m in inside[1:]]
        dists = [_mask(_norm(X - trajs[0], lo, hi, box.periodic), m)
                 for X, m in zip(trajs[1:], both, strict=True)]
        what = ("the Euclidean distance between each sampled trajectory and the trajectory "
                "from the box centre, while both are inside the certified box")
    _tick(progress, total, total, "figures")
    figs = []
    if problem.system.n == 2:
        figs.append(portrait_figure(problem, trajs, t, cycle))
    figs.append(states_figure(problem, trajs, t))
    figs.append(envelope_figure(t - t0, dists, rate, cond, what=what))
    return figs, notes


def integrate_system(f, x0, t) -> np.ndarray:
    """Integrate ``dx/dt = f(t, x)`` from x0 (n,) at times t (T,): shape (T, n).

    Stops early (NaN afterwards) if the state blows up.
    """
    from scipy.integrate import solve_ivp

    def rhs(tt, x):
        return np.asarray(f(tt, x), float).ravel()

    def blowup(tt, x):
        return 1e6 - float(np.abs(x).max())

    blowup.terminal = True
    sol = solve_ivp(rhs, (t[0], t[-1]), np.asarray(x0, float), t_eval=t, rtol=1e-9,
                    atol=1e-12, events=blowup)
    X = np.full((t.size, len(x0)), np.nan)
    X[: sol.y.shape[1]] = sol.y.T
    return X


def limit_cycle(f, x0, t0, horizon, lo, hi, periodic) -> np.ndarray:
    """Samples of the attracting orbit reached from x0: the second half of a long run."""
    t = t0 + np.linspace(0.0, max(10 * horizon, 50.0), 20000)
    X = integrate_system(f, x0, t)
    X = X[np.isfinite(X).all(axis=1)]
    return _wrap(X[X.shape[0] // 2:], lo, hi, periodic)


def _wrap(X, lo, hi, periodic):
    X = np.array(X, float)
    for i in periodic:
        X[:, i] = lo[i] + np.mod(X[:, i] - lo[i], hi[i] - lo[i])
    return X


def _norm(D, lo, hi, periodic):
    """Row norms of differences, periodic coordinates wrapped to the nearest copy."""
    D = np.array(D, float)
    for i in periodic:
        p = hi[i] - lo[i]
        D[:, i] = (D[:, i] + p / 2) % p - p / 2
    return np.linalg.norm(D, axis=1)


def _distance_to_set(X, S, lo, hi, periodic):
    """Distance of each row of X (T, n) to the polyline through the samples S (K, n).

    Point-to-segment distances (periodic coordinates wrapped), so the result does
    not floor at the sample spacing.
    """
    out = np.full(X.shape[0], np.nan)
    S = S[:: max(1, S.shape[0] // 3000)]
    per = np.zeros(X.shape[1])
    for i in periodic:
        per[i] = hi[i] - lo[i]
    safe = np.where(per > 0, per, 1.0)

    def wrap(V):  # differences to the nearest periodic copy
        return np.where(per > 0, (V + per / 2) % safe - per / 2, V)

    A = S[:-1]
    D = wrap(S[1:] - A)  # a segment across the wrap of a periodic coordinate stays short
    dd = np.maximum((D * D).sum(axis=1), 1e-300)
    for k in range(X.shape[0]):
        if not np.isfinite(X[k]).all():
            continue
        P = wrap(X[k] - A)
        u = np.clip((P * D).sum(axis=1) / dd, 0.0, 1.0)
        out[k] = float(np.sqrt(((P - u[:, None] * D) ** 2).sum(axis=1)).min())
    return out


def _inside(X, lo, hi, periodic):
    W = _wrap(X, lo, hi, periodic)
    tol = 1e-9 * np.maximum(1.0, np.abs(hi - lo))
    ok = np.isfinite(W).all(axis=1) & ((W >= lo - tol) & (W <= hi + tol)).all(axis=1)
    return np.logical_and.accumulate(ok)  # once outside, never counted again


def _mask(d, m):
    return np.where(m, d, np.nan)


def _breaks(X, lo, hi, periodic):
    """Wrapped copy for plotting, NaN rows where a periodic coordinate jumps."""
    W = _wrap(X, lo, hi, periodic)
    if not periodic:
        return W
    jump = np.zeros(W.shape[0], bool)
    for i in periodic:
        jump[1:] |= np.abs(np.diff(W[:, i])) > (hi[i] - lo[i]) / 2
    W[jump] = np.nan
    return W


def portrait_figure(problem, trajs, t, cycle) -> Figure:
    """2-D vector field over the certified box with the sampled trajectories (and cycle)."""
    box = problem.region
    lo, hi = np.asarray(box.lower, float), np.asarray(box.upper, float)
    per = tuple(box.periodic)
    pad = np.where([i in per for i in range(2)], 0.0, 0.15 * (hi - lo))
    gx = np.linspace(lo[0] - pad[0], hi[0] + pad[0], 31)
    gy = np.linspace(lo[1] - pad[1], hi[1] + pad[1], 31)
    XX, YY = np.meshgrid(gx, gy)
    f = problem.system.function()
    pts = np.vstack([XX.ravel(), YY.ravel()])
    V = np.asarray(f(t[0], pts), float)
    U, W = V[0].reshape(XX.shape), V[1].reshape(XX.shape)
    fig, ax = plt.subplots(figsize=(7.2, 6))
    ax.streamplot(gx, gy, U, W, color="0.55", density=1.2, linewidth=0.7, arrowsize=0.8)
    ax.add_patch(plt.Rectangle((lo[0], lo[1]), hi[0] - lo[0], hi[1] - lo[1], fill=True,
                               fc="tab:green", alpha=0.08, ec="tab:green", lw=1.5,
                               label="certified region"))
    for i, X in enumerate(trajs):
        W2 = _breaks(X, lo, hi, per)
        c = NOMINAL if i == 0 else PERTURBED[(i - 1) % len(PERTURBED)]
        ax.plot(W2[:, 0], W2[:, 1], color=c, lw=1.6 if i == 0 else 1.1,
                label="from the box centre" if i == 0 else None)
        ax.plot(*X[0], "o", color=c, mec="k", ms=6)
    if cycle is not None:
        C = _breaks(cycle, lo, hi, per)
        ax.plot(C[:, 0], C[:, 1], color="tab:red", lw=2.6, label="attracting orbit (limit cycle)")
    ax.set_xlim(gx[0], gx[-1])
    ax.set_ylim(gy[0], gy[-1])
    ax.set_xlabel(problem.names[0] + (" (periodic)" if 0 in per else ""))
    ax.set_ylabel(problem.names[1] + (" (periodic)" if 1 in per else ""))
    ax.set_title("phase portrait: vector field and sampled trajectories")
    ax.legend(loc="upper right", fontsize=8, framealpha=0.9)
    fig.tight_layout()
    return Figure("portrait", "phase portrait",
                  "Streamlines of the vector field (grey) over the certified "
                  "box (green) with a 15 % margin, trajectories from sampled initial conditions "
                  "(circles)" + (" and the attracting orbit (red)" if cycle is not None else "")
                  + ". Periodic coordinates are wrapped into the box.", _png(fig))


def states_figure(problem, trajs, t) -> Figure:
    """Every state over time for the sampled trajectories (periodic states wrapped)."""
    box = problem.region
    lo, hi = np.asarray(box.lower, float), np.asarray(box.upper, float)
    n = problem.system.n
    k = min(n, 4)
    fig, axes = plt.subplots(k, 1, figsize=(8, 1.9 * k + 0.8), sharex=True, squeeze=False)
    for j, ax in enumerate(axes[:, 0]):
        ax.axhspan(lo[j], hi[j], color="tab:green", alpha=0.08)
        for i, X in enumerate(trajs):
            W = _breaks(X, lo, hi, tuple(box.periodic))
            c = NOMINAL if i == 0 else PERTURBED[(i - 1) % len(PERTURBED)]
            ax.plot(t, W[:, j], color=c, lw=1.5 if i == 0 else 1.0)
        ax.set_ylabel(problem.names[j])
        ax.grid(True, alpha=0.25)
    axes[-1, 0].set_xlabel("t [s]")
    axes[0, 0].set_title("sampled initial conditions converging (certified box shaded)")
    fig.tight_layout()
    more = f" (first {k} of {n} states)" if n > k else ""
    return Figure("states", "states over time",
                  f"Each state over time{more} for the trajectory from the box centre (black) "
                  "and the sampled ones; the certified range of each state is shaded.",
                  _png(fig))
