"""Delay margin of the formation consensus: ``python -m uav_agent.consensus_cli --config FILE``.

Prints the graph (n, edges, connected), the Laplacian eigenvalues, the gains and the delay margin
τ*; ``--tau`` overrides the configured delay; ``--figure out.png`` simulates the Eq. (16) closed
loop for τ = 0.5 τ* and τ = 1.2 τ* and plots the formation error; ``--json out.json`` writes the
numbers. A bad file, key or value prints one message naming file, key and rule, exit code 2.
The configuration itself (reading and validating the file) is uav_agent.formation_config.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

import numpy as np

from uav_agent.consensus import formation_error, offsets_from_slots, simulate_closed_loop, velocity_disagreement
from uav_agent.delay_margin import DelayMargin, delay_margin, leader_follower_margin, spectral_abscissa
from uav_agent.formation_config import ConfigError, FormationConfig, load_config


def _simulate(cfg: FormationConfig, tau: float, dt: float) -> dict[str, np.ndarray]:
    """Eq. (16) closed loop from perturbed line-abreast slots (heading +x: world = body offsets)."""
    sim = cfg.simulation
    rng = np.random.default_rng(sim.seed)
    n = cfg.graph.n
    x0 = cfg.offsets + rng.normal(0.0, sim.position_spread, (n, 3))
    v0 = cfg.v_s + rng.normal(0.0, sim.velocity_spread, (n, 3))
    r = offsets_from_slots(cfg.offsets)
    res = simulate_closed_loop(cfg.graph.adjacency, cfg.gains, cfg.h, cfg.v_s, tau, x0, v0, sim.t_final, dt, r)
    return {
        "t": res.t,
        "formation_error": formation_error(res.positions, r),
        "velocity_disagreement": velocity_disagreement(res.velocities),
        "velocity_error": np.linalg.norm(res.velocities - cfg.v_s, axis=-1).max(axis=-1),
    }


def _figure(runs: dict[str, dict[str, np.ndarray]], tau_star: float, path: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(8, 6.5), sharex=True)
    for label, run in runs.items():
        ax1.semilogy(run["t"], run["formation_error"], label=label)
        ax2.semilogy(run["t"], run["velocity_error"], label=label)
    ax1.set_ylabel("formation error max |x_m − x_n − r_mn| (m)")
    ax2.set_ylabel("max |v_m − v_s| (m/s)")
    ax2.set_xlabel("t (s)")
    ax1.set_title(f"Eq. (16) closed loop, delay margin τ* = {tau_star:.3f} s")
    for ax in (ax1, ax2):
        ax.grid(True, which="both", alpha=0.3)
        ax.legend()
    fig.tight_layout()
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    plt.close(fig)


def _report(cfg: FormationConfig, path: str, margin: DelayMargin, tau: float) -> dict[str, Any]:
    g = cfg.graph
    eig = g.laplacian_eigenvalues()
    eig_json = [float(e) for e in eig] if not g.directed else [[float(e.real), float(e.imag)] for e in eig]
    stable = bool(tau < margin.tau)
    abscissa = spectral_abscissa(g.laplacian, cfg.gains, cfg.h, tau)
    print(f"config: {path}")
    kind = "directed" if g.directed else "undirected"
    roots = g.spanning_tree_roots().tolist()
    conn = "yes" if g.is_connected else "no"
    print(f"graph: n = {g.n}, {kind}, {len(g.edges())} edges, connected: {conn} (spanning-tree roots {roots})")
    arrow = "<-" if g.directed else "-"
    print("edges: " + ", ".join(f"{m}{arrow}{k} ({w:g})" for m, k, w in g.edges()))
    print("Laplacian eigenvalues: " + " ".join(f"{e:.4f}" for e in eig))
    k = cfg.gains
    print(f"gains: k1 = {k.k1:g} 1/s^2, k2 = {k.k2:g} 1/s, k3 = {k.k3:g} 1/s; h = {cfg.h.tolist()}")
    crit = "" if margin.eigenvalue is None else f", critical eigenvalue {margin.eigenvalue.real:.4f}"
    print(f"delay margin: tau* = {margin.tau:.4f} s (omega = {margin.omega:.4f} rad/s{crit}, {margin.method})")
    verdict = "stable" if stable else "UNSTABLE"
    ratio = tau / margin.tau if np.isfinite(margin.tau) and margin.tau > 0 else float("nan")
    print(f"delay tau = {tau:g} s: {verdict} (tau/tau* = {ratio:.3f}, rightmost root real part {abscissa:+.4f} 1/s)")
    flown = leader_follower_margin(g.laplacian, cfg.formation_gains, cfg.leader)
    f = cfg.formation_gains
    print(f"flown controller (leader_follower, reference {cfg.reference}, leader {cfg.leader}): kp = {f.kp:g} 1/s^2, "
          f"kd = {f.kd:g} 1/s, k1 = {f.k1:g} 1/s^2, k2 = {f.k2:g} 1/s: tau*_LF = {flown.tau:.4f} s "
          f"(omega = {flown.omega:.4f} rad/s), tau*_LF / tau = {flown.tau / tau if tau > 0 else np.inf:.2f}")
    return {
        "config": path,
        "n": g.n,
        "directed": g.directed,
        "edges": [[m, n, w] for m, n, w in g.edges()],
        "connected": g.is_connected,
        "spanning_tree_roots": roots,
        "laplacian_eigenvalues": eig_json,
        "gains": {"k1": k.k1, "k2": k.k2, "k3": k.k3},
        "h": cfg.h.tolist(),
        "tau_star": margin.tau,
        "omega": margin.omega,
        "method": margin.method,
        "tau": tau,
        "stable": stable,
        "spectral_abscissa": abscissa,
        "leader_follower": {"kp": f.kp, "kd": f.kd, "k1": f.k1, "k2": f.k2, "leader": cfg.leader,
                            "reference": cfg.reference, "tau_star": flown.tau, "omega": flown.omega},
    }


def main(argv: list[str] | None = None) -> int:
    """CLI entry point; returns the exit code (0 ok, 2 bad arguments or configuration)."""
    parser = argparse.ArgumentParser(prog="python -m uav_agent.consensus_cli", description=__doc__.splitlines()[0])
    parser.add_argument("--config", default="config/formation.yaml", help="formation YAML (default: %(default)s)")
    parser.add_argument("--tau", type=float, help="communication delay to assess, s (default: consensus.tau)")
    parser.add_argument("--figure", help="write the τ = 0.5τ*/1.2τ* formation-error figure (PNG)")
    parser.add_argument("--json", help="write the numbers as JSON")
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:
        return 0 if exc.code == 0 else 2
    if args.tau is not None and not (np.isfinite(args.tau) and args.tau >= 0):
        print(f"error: --tau: must be a finite number ≥ 0, got {args.tau}", file=sys.stderr)
        return 2
    try:
        cfg = load_config(args.config)
    except ConfigError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    margin = delay_margin(cfg.graph.laplacian, cfg.gains, cfg.h)
    tau = cfg.tau if args.tau is None else float(args.tau)
    out = _report(cfg, args.config, margin, tau)
    if args.figure:
        if not (np.isfinite(margin.tau) and margin.tau > 0):
            print(f"error: --figure needs a finite, positive delay margin (tau* = {margin.tau})", file=sys.stderr)
            return 2
        dt = min(cfg.simulation.dt, 0.1 * margin.tau)
        runs = {}
        for factor in (0.5, 1.2):
            run = _simulate(cfg, factor * margin.tau, dt)
            runs[f"τ = {factor:g} τ* = {factor * margin.tau:.3f} s"] = run
            e0, e1 = run["formation_error"][0], run["formation_error"][-1]
            v1 = run["velocity_error"][-1]
            print(
                f"simulated tau = {factor:g} tau* ({factor * margin.tau:.4f} s), dt = {dt:g} s: formation error "
                f"{e0:.4g} m -> {e1:.4g} m, max |v - v_s| -> {v1:.4g} m/s at t = {run['t'][-1]:g} s"
            )
            out[f"simulation_{factor:g}"] = {
                "tau": factor * margin.tau,
                "formation_error_initial": float(e0),
                "formation_error_final": float(e1),
                "velocity_error_final": float(v1),
            }
        _figure(runs, margin.tau, args.figure)
        print(f"figure: {args.figure}")
    if args.json:
        Path(args.json).parent.mkdir(parents=True, exist_ok=True)
        Path(args.json).write_text(json.dumps(out, indent=2) + "\n")
        print(f"json: {args.json}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
