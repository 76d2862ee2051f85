#!/usr/bin/python3
"""Figures of a finished `fmpc run`: plot.py DIR reads DIR/trajectory.csv and DIR/scenario.yaml and
writes, into DIR:
  paths_xy.png    x-y paths, obstacles, safety circles (radius D/2: two circles that do not overlap
                  mean two quadcopters at least D apart), start (o) and end (x) markers
  paths_3d.png    3-D paths
  distances.png   distances between quadcopters (neighbours solid, others dotted) and to the
                  obstacles over time, with D and E
  controls.png    the commands u_x, u_y, u_z of every quadcopter with the velocity limits
  consensus.png   the virtual agents z_i = x_i - d_i reaching consensus (Fig. 8b); with a mission,
                  d_i is the displacement of the slot quadcopter i holds, and a panel shows the slots
With a mission (issue 14: mission.csv and summary.json's "mission"), paths_xy.png also draws the
leader's path and where each event began, every time plot marks the event times, and
  mission.png     the formation's reference point against the leader: x-y and the error over time
Debian's matplotlib (Agg backend) and PyYAML only."""
import json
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


def load_mission(folder, sc, t):
    """mission.csv and summary.json's mission events, or None without a mission: the leader [steps x 3]
    (None without one), the last event applied, the slots [steps x n], the displacements in force
    [steps x n x 3] and the events (at, kind, points)."""
    path = os.path.join(folder, "mission.csv")
    if not os.path.exists(path):
        return None
    with open(path) as f:
        rows = list(csv.DictReader(f))
    n = len(sc["agents"])
    with open(os.path.join(folder, "summary.json")) as f:
        events = (json.load(f).get("mission") or {}).get("events") or []
    leader = None
    if rows and rows[0]["leader_x"] != "":
        leader = np.array([[float(r["leader_x"]), float(r["leader_y"]), float(r["leader_z"])] for r in rows])
    applied = np.array([int(r["event"]) for r in rows])
    slots = np.array([[int(r[f"slot_{i}"]) for i in range(n)] for r in rows])
    base = np.array([a["displacement"] for a in sc["agents"]], dtype=float)
    disp = np.zeros((len(rows), n, 3))
    for k in range(len(rows)):
        formation = base
        for e in events[: applied[k] + 1]:
            if e["kind"] == "formation":
                formation = np.array(e["formation"], dtype=float)
        disp[k] = formation[slots[k]]
    return {"leader": leader, "applied": applied, "slots": slots, "disp": disp, "events": events}


def mark_events(ax, mission):
    """Vertical lines at the events' times (with their index)."""
    if mission is None:
        return
    for e in mission["events"]:
        ax.axvline(e["at"], color="0.5", ls="-.", lw=0.8)
        ax.text(e["at"], 1.0, f" {e['index']}: {e['kind']}", transform=ax.get_xaxis_transform(), fontsize=6,
                va="top", ha="left", color="0.35", rotation=90)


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


def paths_xy(folder, sc, t, x, mission=None):
    n = x.shape[1]
    d = sc["controller"]["collision"]["safety_distance"]
    col = colours(n)
    fig, ax = plt.subplots(figsize=(7, 6.5))
    draw_obstacles(ax, sc, d)
    if mission is not None and mission["leader"] is not None:
        lead = mission["leader"]
        ax.plot(lead[:, 0], lead[:, 1], "k--", lw=1.2, label="leader")
        for e in mission["events"]:
            k = min(int(np.searchsorted(t, e["at"] - 1e-9)), len(t) - 1)
            ax.plot(lead[k, 0], lead[k, 1], "kD", ms=5)
            ax.annotate(f"{e['index']}: {e['kind']} @ {e['at']:g} s", lead[k, :2], fontsize=7, xytext=(4, 4),
                        textcoords="offset points")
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


def distances(folder, sc, t, x, mission=None):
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
    mark_events(ax, mission)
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


def controls(folder, sc, t, u, mission=None):
    n = u.shape[1]
    col = colours(n)
    lim = sc["controller"]["velocity_limit"]
    fig, axes = plt.subplots(3, 1, figsize=(8, 7), sharex=True)
    for a, name in enumerate(["u_x", "u_y", "u_z"]):
        for i in range(n):
            axes[a].step(t, u[:, i, a], where="post", color=col[i], lw=1, label=f"quadcopter {i}" if a == 0 else None)
        for v in lim:
            axes[a].axhline(v, color="0.4", ls="--", lw=0.8)
        mark_events(axes[a], mission)
        axes[a].set_ylabel(f"${name}$ [m/s]")
        axes[a].grid(alpha=0.3)
    axes[0].set_title(f"{sc['name']}: commands (dashed: velocity limits)", fontsize=9)
    axes[0].legend(fontsize=7, ncol=4, loc="upper right")
    axes[-1].set_xlabel("t [s]")
    fig.tight_layout()
    fig.savefig(os.path.join(folder, "controls.png"), dpi=120)
    plt.close(fig)


def consensus(folder, sc, t, x, mission=None):
    n = x.shape[1]
    col = colours(n)
    dsp = np.array([a["displacement"] for a in sc["agents"]])
    if mission is not None and len(mission["disp"]) == len(t):
        z = x - mission["disp"]  # Eq. 2 with the slot each quadcopter holds
    else:
        z = x - dsp[None, :, :]  # Eq. 2
    fig, axes = plt.subplots(1, 3 if mission is not None else 2, figsize=(16 if mission is not None else 11, 4.5))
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
    lead = mission["leader"] if mission is not None else None
    controlled = [i for i, a in enumerate(sc["agents"]) if a.get("controlled", True)]
    if lead is not None:  # every controlled quadcopter against leader + its slot
        for i in controlled:
            err = np.maximum(err, np.linalg.norm(z[:, i] - lead, axis=1))
    else:
        for i in range(n):
            for j in range(i + 1, n):
                err = np.maximum(err, np.linalg.norm(z[:, i] - z[:, j], axis=1))
    axes[1].semilogy(t, np.maximum(err, 1e-6), color="k")
    mark_events(axes[1], mission)
    tol = (sc.get("success") or {}).get("formation_tolerance", 0.05)
    axes[1].axhline(tol, color="g", ls="--", label=f"tolerance {tol:g} m")
    axes[1].set_xlabel("t [s]")
    axes[1].set_ylabel("max |z_i - L| [m]" if lead is not None else "max |z_i - z_j| [m]")
    axes[1].set_title("formation error (against the leader)" if lead is not None
                      else "formation error (consensus of the virtual agents)", fontsize=9)
    axes[1].grid(alpha=0.3, which="both")
    axes[1].legend(fontsize=8)
    if mission is not None:
        for i in range(n):
            axes[2].step(t, mission["slots"][:, i] + 0.06 * (i - n / 2) / max(n, 1), where="post", color=col[i], label=f"quadcopter {i}")
        mark_events(axes[2], mission)
        axes[2].set_xlabel("t [s]")
        axes[2].set_ylabel("slot")
        axes[2].set_yticks(range(n))
        axes[2].set_title("slots held (assign: optimal reassigns them)", fontsize=9)
        axes[2].grid(alpha=0.3)
        axes[2].legend(fontsize=7)
    fig.suptitle(sc["name"], fontsize=10)
    fig.tight_layout()
    fig.savefig(os.path.join(folder, "consensus.png"), dpi=120)
    plt.close(fig)


def mission_plot(folder, sc, t, x, mission):
    """The formation's reference point (mean over controlled quadcopters of x_i - d_i) against the leader."""
    lead = mission["leader"]
    if lead is None or len(lead) != len(t):
        return False
    controlled = [i for i, a in enumerate(sc["agents"]) if a.get("controlled", True)]
    ref = np.mean((x - mission["disp"])[:, controlled], axis=1)
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.5))
    axes[0].plot(lead[:, 0], lead[:, 1], "k--", lw=1.2, label="leader")
    axes[0].plot(ref[:, 0], ref[:, 1], color="tab:red", lw=1.2, label="formation's reference point")
    axes[0].set_aspect("equal", adjustable="datalim")
    axes[0].set_xlabel("x [m]")
    axes[0].set_ylabel("y [m]")
    axes[0].grid(alpha=0.3)
    axes[0].legend(fontsize=8)
    axes[1].plot(t, np.linalg.norm(ref - lead, axis=1), color="tab:red")
    mark_events(axes[1], mission)
    axes[1].set_xlabel("t [s]")
    axes[1].set_ylabel("|reference point - leader| [m]")
    axes[1].grid(alpha=0.3)
    fig.suptitle(f"{sc['name']}: tracking the leader", fontsize=10)
    fig.tight_layout()
    fig.savefig(os.path.join(folder, "mission.png"), dpi=120)
    plt.close(fig)
    return True


def main():
    if len(sys.argv) != 2:
        print(__doc__, file=sys.stderr)
        return 2
    folder = sys.argv[1]
    sc, t, x, u = load(folder)
    mission = load_mission(folder, sc, t)
    paths_xy(folder, sc, t, x, mission)
    paths_3d(folder, sc, t, x)
    distances(folder, sc, t, x, mission)
    controls(folder, sc, t, u, mission)
    consensus(folder, sc, t, x, mission)
    extra = ",mission" if mission is not None and mission_plot(folder, sc, t, x, mission) else ""
    print(f"plot: {folder}/{{paths_xy,paths_3d,distances,controls,consensus{extra}}}.png")
    return 0


if __name__ == "__main__":
    sys.exit(main())
