#!/usr/bin/python3
"""Figures of a finished `fmpc run`: plot.py DIR reads DIR/trajectory.csv and DIR/scenario.yaml and
writes, into DIR:
  paths_xy.png    x-y paths, obstacles, safety circles (radius D/2: two circles that do not overlap
                  mean two quadcopters at least D apart), start (o) and end (x) markers
  paths_3d.png    3-D paths
  distances.png   distances between quadcopters (neighbours solid, others dotted) and to the
                  obstacles over time, with D and E
  controls.png    the commands u_x, u_y, u_z of every quadcopter with the velocity limits
  consensus.png   the virtual agents z_i = x_i - d_i reaching consensus (Fig. 8b)
Debian's matplotlib (Agg backend) and PyYAML only."""
import csv
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import yaml  # noqa: E402


def load(folder):
    with open(os.path.join(folder, "scenario.yaml")) as f:
        sc = yaml.safe_load(f)
    with open(os.path.join(folder, "trajectory.csv")) as f:
        rows = list(csv.DictReader(f))
    n = len(sc["agents"])
    steps = len(rows) // n
    t = np.array([float(rows[k * n]["t"]) for k in range(steps)])
    x = np.zeros((steps, n, 3))
    u = np.zeros((steps, n, 3))
    for idx, r in enumerate(rows):
        k, i = idx // n, int(r["agent"])
        x[k, i] = [float(r["x"]), float(r["y"]), float(r["z"])]
        u[k, i] = [float(r["ux"]), float(r["uy"]), float(r["uz"])]
    return sc, t, x, u


def colours(n):
    cmap = plt.get_cmap("tab10" if n <= 10 else "turbo")
    return [cmap(i if n <= 10 else i / max(1, n - 1)) for i in range(n)]


def draw_obstacles(ax, sc, d):
    for o in sc.get("obstacles") or []:
        kind = o["type"]
        if kind in ("cylinder", "sphere"):
            c, r = o["center"][:2], o["radius"]
            ax.add_patch(plt.Circle(c, max(r, 0.02), color="0.3", zorder=3))
            ax.add_patch(plt.Circle(c, r + d, fill=False, ls=":", color="0.3", zorder=3))
        elif kind == "box":
            lo, hi = o["min"], o["max"]
            ax.add_patch(plt.Rectangle(lo[:2], hi[0] - lo[0], hi[1] - lo[1], color="0.3", zorder=3))


def paths_xy(folder, sc, t, x):
    n = x.shape[1]
    d = sc["controller"]["collision"]["safety_distance"]
    col = colours(n)
    fig, ax = plt.subplots(figsize=(7, 6.5))
    draw_obstacles(ax, sc, d)
    for i in range(n):
        ax.plot(x[:, i, 0], x[:, i, 1], color=col[i], lw=1.5, label=f"quadcopter {i}")
        ax.plot(x[0, i, 0], x[0, i, 1], "o", color=col[i], ms=7)
        ax.plot(x[-1, i, 0], x[-1, i, 1], "x", color=col[i], ms=9, mew=2)
        for k in (0, -1):
            ax.add_patch(plt.Circle(x[k, i, :2], d / 2, fill=False, ls="--", lw=0.8, color=col[i]))
    ax.set_aspect("equal")
    ax.autoscale_view()
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title(f"{sc['name']}: x-y paths\no start, x end; dashed circles: D/2 = {d / 2:g} m; dotted: obstacle + D", fontsize=9)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="best")
    fig.tight_layout()
    fig.savefig(os.path.join(folder, "paths_xy.png"), dpi=120)
    plt.close(fig)


def paths_3d(folder, sc, t, x):
    n = x.shape[1]
    col = colours(n)
    fig = plt.figure(figsize=(7, 6))
    ax = fig.add_subplot(projection="3d")
    for i in range(n):
        ax.plot(x[:, i, 0], x[:, i, 1], x[:, i, 2], color=col[i], label=f"quadcopter {i}")
        ax.scatter(*x[0, i], color=col[i], marker="o")
        ax.scatter(*x[-1, i], color=col[i], marker="x", s=50)
    zlo, zhi = x[:, :, 2].min() - 0.5, x[:, :, 2].max() + 0.5
    for o in sc.get("obstacles") or []:
        if o["type"] == "cylinder":
            a = np.linspace(0, 2 * np.pi, 24)
            cx, cy, r = o["center"][0], o["center"][1], max(o["radius"], 0.02)
            for z in np.linspace(zlo, zhi, 5):
                ax.plot(cx + r * np.cos(a), cy + r * np.sin(a), z, color="0.3", lw=0.8)
            ax.plot([cx, cx], [cy, cy], [zlo, zhi], color="0.3", lw=2)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("z [m]")
    ax.set_title(f"{sc['name']}: 3-D paths", fontsize=9)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(os.path.join(folder, "paths_3d.png"), dpi=120)
    plt.close(fig)


def clearance(o, p, planar):
    if o["type"] in ("cylinder", "sphere") and (planar or o["type"] == "cylinder"):
        c = np.array(o["center"][:2])
        return np.maximum(np.linalg.norm(p[:, :2] - c, axis=1) - o["radius"], 0.0)
    if o["type"] == "sphere":
        return np.maximum(np.linalg.norm(p - np.array(o["center"]), axis=1) - o["radius"], 0.0)
    lo, hi = np.array(o["min"]), np.array(o["max"])
    q = np.clip(p, lo, hi)
    dd = p - q
    if planar:
        dd[:, 2] = 0
    return np.linalg.norm(dd, axis=1)


def distances(folder, sc, t, x):
    n = x.shape[1]
    c = sc["controller"]
    d, e = c["collision"]["safety_distance"], c["connectivity"]["max_distance"]
    planar = c["collision"]["plane"] == "xy"
    adj = np.array(sc["graph"]["adjacency"])
    obstacles = sc.get("obstacles") or []
    fig, axes = plt.subplots(2 if obstacles else 1, 1, figsize=(8, 6.5 if obstacles else 4), sharex=True, squeeze=False)
    ax = axes[0, 0]
    cmap = plt.get_cmap("tab20")
    pair = 0
    for i in range(n):
        for j in range(i + 1, n):
            diff = x[:, i] - x[:, j]
            dist = np.linalg.norm(diff[:, :2] if planar else diff, axis=1)
            neighbours = adj[i][j] or adj[j][i]
            ax.plot(t, dist, ls="-" if neighbours else ":", lw=1.2, color=cmap(pair % 20),
                    label=f"{i}-{j}" if n <= 8 else None)
            pair += 1
    ax.axhline(d, color="r", ls="--", lw=1.2, label=f"D = {d:g} m")
    if c["connectivity"]["constraints"] != "none":
        ax.axhline(e, color="b", ls="--", lw=1.2, label=f"E = {e:g} m")
    ax.set_ylabel("distance [m]" + (" (x-y plane)" if planar else ""))
    ax.set_title(f"{sc['name']}: distances between quadcopters (solid: neighbours)", fontsize=9)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, ncol=4, loc="upper right")
    if obstacles:
        ax = axes[1, 0]
        col = colours(n)
        for i in range(n):
            cl = np.min([clearance(o, x[:, i], planar) for o in obstacles], axis=0)
            ax.plot(t, cl, color=col[i], label=f"quadcopter {i}")
        ax.axhline(d, color="r", ls="--", lw=1.2, label=f"D = {d:g} m")
        ax.set_ylabel("clearance to nearest obstacle [m]")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, ncol=3, loc="upper right")
    axes[-1, 0].set_xlabel("t [s]")
    fig.tight_layout()
    fig.savefig(os.path.join(folder, "distances.png"), dpi=120)
    plt.close(fig)


def controls(folder, sc, t, u):
    n = u.shape[1]
    col = colours(n)
    lim = sc["controller"]["velocity_limit"]
    fig, axes = plt.subplots(3, 1, figsize=(8, 7), sharex=True)
    for a, name in enumerate(["u_x", "u_y", "u_z"]):
        for i in range(n):
            axes[a].step(t, u[:, i, a], where="post", color=col[i], lw=1, label=f"quadcopter {i}" if a == 0 else None)
        for v in lim:
            axes[a].axhline(v, color="0.4", ls="--", lw=0.8)
        axes[a].set_ylabel(f"${name}$ [m/s]")
        axes[a].grid(alpha=0.3)
    axes[0].set_title(f"{sc['name']}: commands (dashed: velocity limits)", fontsize=9)
    axes[0].legend(fontsize=7, ncol=4, loc="upper right")
    axes[-1].set_xlabel("t [s]")
    fig.tight_layout()
    fig.savefig(os.path.join(folder, "controls.png"), dpi=120)
    plt.close(fig)


def consensus(folder, sc, t, x):
    n = x.shape[1]
    col = colours(n)
    dsp = np.array([a["displacement"] for a in sc["agents"]])
    z = x - dsp[None, :, :]  # Eq. 2
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.5))
    for i in range(n):
        axes[0].plot(z[:, i, 0], z[:, i, 1], color=col[i], label=f"z_{i}")
        axes[0].plot(z[0, i, 0], z[0, i, 1], "o", color=col[i])
        axes[0].plot(z[-1, i, 0], z[-1, i, 1], "x", color=col[i], ms=9, mew=2)
    axes[0].set_aspect("equal", adjustable="datalim")
    axes[0].set_xlabel("x [m]")
    axes[0].set_ylabel("y [m]")
    axes[0].set_title("virtual agents z_i = x_i - d_i in x-y (o start, x end)", fontsize=9)
    axes[0].grid(alpha=0.3)
    axes[0].legend(fontsize=7)
    err = np.zeros(len(t))
    for i in range(n):
        for j in range(i + 1, n):
            err = np.maximum(err, np.linalg.norm(z[:, i] - z[:, j], axis=1))
    axes[1].semilogy(t, np.maximum(err, 1e-6), color="k")
    tol = (sc.get("success") or {}).get("formation_tolerance", 0.05)
    axes[1].axhline(tol, color="g", ls="--", label=f"tolerance {tol:g} m")
    axes[1].set_xlabel("t [s]")
    axes[1].set_ylabel("max |z_i - z_j| [m]")
    axes[1].set_title("formation error (consensus of the virtual agents)", fontsize=9)
    axes[1].grid(alpha=0.3, which="both")
    axes[1].legend(fontsize=8)
    fig.suptitle(sc["name"], fontsize=10)
    fig.tight_layout()
    fig.savefig(os.path.join(folder, "consensus.png"), dpi=120)
    plt.close(fig)


def main():
    if len(sys.argv) != 2:
        print(__doc__, file=sys.stderr)
        return 2
    folder = sys.argv[1]
    sc, t, x, u = load(folder)
    paths_xy(folder, sc, t, x)
    paths_3d(folder, sc, t, x)
    distances(folder, sc, t, x)
    controls(folder, sc, t, u)
    consensus(folder, sc, t, x)
    print(f"plot: {folder}/{{paths_xy,paths_3d,distances,controls,consensus}}.png")
    return 0


if __name__ == "__main__":
    sys.exit(main())
