#!/usr/bin/python3
"""The `fmpc` binary as a user sees it: exit codes, messages and outputs of run / validate / plot /
experiment. Usage: test_cli.py FMPC_BINARY SOURCE_DIR [unittest args]"""
import csv
import json
import os
import subprocess
import sys
import tempfile
import unittest

FMPC = SOURCE = None

GOOD = """name: cli test
seed: 1
dt: 0.1
duration: 2
agents:
  - {position: [0, 0, 1], displacement: [2, 2, 0]}
  - {position: [2, 2, 1], displacement: [0, 0, 0]}
graph: complete
controller:
  collision: {safety_distance: 0.5}
  connectivity: {max_distance: 3.0}
noise: {position_stddev: 0.01}
"""


def run(*args, env=None):
    e = dict(os.environ)
    e["FMPC_SOURCE_DIR"] = SOURCE
    if env:
        e.update(env)
    return subprocess.run([FMPC, *args], capture_output=True, text=True, env=e, timeout=600)


class Cli(unittest.TestCase):
    def setUp(self):
        self.tmp = tempfile.TemporaryDirectory(prefix="fmpc_cli_")
        self.dir = self.tmp.name

    def tearDown(self):
        self.tmp.cleanup()

    def write(self, name, text):
        path = os.path.join(self.dir, name)
        with open(path, "w") as f:
            f.write(text)
        return path

    def test_validate_every_shipped_scenario(self):
        folder = os.path.join(SOURCE, "scenarios")
        names = sorted(n for n in os.listdir(folder) if n.endswith(".yaml"))
        self.assertIn("gazebo_column.yaml", names)
        for n in names:
            r = run("validate", os.path.join(folder, n))
            if r.returncode == 2 and "dynamics.model: mujoco is not available in this build" in r.stderr:
                continue  # a rigid-body scenario in a build with FMPC_WITH_MUJOCO=OFF: the right refusal
            self.assertEqual(r.returncode, 0, n + ": " + r.stderr)
            self.assertIn("valid", r.stdout)

    def test_bad_input_exit_2_and_nothing_written(self):
        cases = {
            "missing.yaml": (GOOD.replace("duration: 2\n", ""), "missing.yaml: duration: required key is missing"),
            "unknown.yaml": (GOOD.replace("seed: 1", "sead: 1"), "unknown.yaml: unknown key 'sead' (did you mean 'seed'?)"),
            "type.yaml": (GOOD.replace("dt: 0.1", "dt: [0.1]"), "type.yaml: dt: expected a number, got a list"),
            "nan.yaml": (GOOD.replace("dt: 0.1", "dt: .nan"), "nan.yaml: dt: .nan is not a number"),
            "period.yaml": (GOOD.replace("dt: 0.1", "dt: -1"), "period.yaml: dt: -1 must be greater than 0"),
            "e_le_d.yaml": (GOOD.replace("max_distance: 3.0", "max_distance: 0.4"),
                            "e_le_d.yaml: controller.connectivity.max_distance: 0.4 must be greater than "
                            "controller.collision.safety_distance (0.5)"),
            "hu.yaml": (GOOD.replace("controller:\n", "controller:\n  control_horizon: 16\n"),
                        "hu.yaml: controller.control_horizon: 16 must not exceed controller.prediction_horizon (15)"),
            "adj.yaml": (GOOD.replace("graph: complete", "graph: {adjacency: [[0, 1, 1], [1, 0, 1], [1, 1, 0]]}"),
                         "adj.yaml: graph.adjacency: is 3 x 3 but there are 2 quadcopters"),
            "edge.yaml": (GOOD.replace("graph: complete", "graph: {edges: [[0, 2]]}"), "edge.yaml: graph.edges[0][1]: 2 must be in [0, 1]"),
            "tree.yaml": (GOOD.replace("graph: complete", "graph: {adjacency: [[0, 0], [0, 0]]}"),
                          "tree.yaml: graph: has no spanning tree (Assumption 3)"),
            "close.yaml": (GOOD.replace("[2, 2, 1], displacement", "[0.2, 0.2, 1], displacement"),
                           "close.yaml: agents[1].position: starts 0.2828 m from quadcopter 0"),
            "inside.yaml": (GOOD + "obstacles: [{type: sphere, center: [0, 0, 1], radius: 0.3}]\n",
                            "inside.yaml: agents[0].position: starts inside obstacles[0]"),
            "empty.yaml": ("", "empty.yaml: the file is empty"),
            "notyaml.yaml": ("{{{ :: ]]\n", "notyaml.yaml: line 1, column"),
        }
        for name, (text, expected) in cases.items():
            path = self.write(name, text)
            out = os.path.join(self.dir, "out_" + name)
            r = run("run", path, "--out", out)
            self.assertEqual(r.returncode, 2, name + ": " + r.stderr)
            self.assertIn(expected, r.stderr, name)
            self.assertFalse(os.path.exists(out), name + ": the output folder must not be created")
            r = run("validate", path)
            self.assertEqual(r.returncode, 2, name)
            self.assertIn(expected, r.stderr, name)
        r = run("run", os.path.join(self.dir, "does_not_exist.yaml"))
        self.assertEqual(r.returncode, 2)
        self.assertIn("cannot be opened", r.stderr)
        r = run("run", self.write("ok.yaml", GOOD), "--bogus")
        self.assertEqual(r.returncode, 2)

    def read_rows(self, folder):
        with open(os.path.join(folder, "trajectory.csv")) as f:
            return list(csv.reader(f))

    def test_outputs_and_determinism(self):
        path = self.write("ok.yaml", GOOD)
        a, b, c = (os.path.join(self.dir, x) for x in "abc")
        self.assertEqual(run("run", path, "--out", a).returncode, 0)
        self.assertEqual(run("run", path, "--out", b).returncode, 0)
        self.assertEqual(run("run", path, "--out", c, "--seed", "7").returncode, 0)
        ra, rb, rc = self.read_rows(a), self.read_rows(b), self.read_rows(c)
        self.assertEqual(ra[0], "step,t,agent,x,y,z,ux,uy,uz,status,solve_us".split(","))
        self.assertEqual(len(ra), 1 + 2 * 21)  # header + 2 quadcopters x steps 0..20
        self.assertEqual([r[:3] for r in ra[1:3]], [["0", "0.0000", "0"], ["0", "0.0000", "1"]])
        # Same seed: identical but for the wall-clock column solve_us.
        self.assertEqual([r[:-1] for r in ra], [r[:-1] for r in rb])
        self.assertNotEqual([r[:-1] for r in ra], [r[:-1] for r in rc])
        with open(os.path.join(a, "summary.json")) as f:
            s = json.load(f)
        for key in ["success", "converged_step", "final_formation_error", "min_agent_distance", "min_obstacle_clearance",
                    "max_edge_distance", "collisions", "connectivity_violations", "steps", "solve_us", "statuses"]:
            self.assertIn(key, s)
        self.assertEqual(set(s["solve_us"]), {"median", "p99", "max"})
        self.assertEqual(s["steps"], 21)
        self.assertIsNone(s["min_obstacle_clearance"])
        self.assertEqual(sum(s["statuses"].values()), 42)
        # The resolved scenario written beside it runs to the same trajectory.
        d = os.path.join(self.dir, "d")
        self.assertEqual(run("run", os.path.join(a, "scenario.yaml"), "--out", d).returncode, 0)
        self.assertEqual([r[:-1] for r in ra], [r[:-1] for r in self.read_rows(d)])
        with open(os.path.join(c, "summary.json")) as f:
            self.assertEqual(json.load(f)["seed"], 7)

    def test_experiment_table1_small(self):
        out1, out2 = os.path.join(self.dir, "t1"), os.path.join(self.dir, "t2")
        r = run("experiment", "table1", "--runs", "2", "--jobs", "2", "--out", out1)
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertIn("Table 1", r.stdout)
        with open(os.path.join(out1, "table1.csv")) as f:
            rows = list(csv.DictReader(f))
        with open(os.path.join(out1, "table1.csv")) as f:
            header = f.readline().strip().split(",")
        self.assertEqual(header[:8], "formulation,agents,architecture,constraints,runs,successes,success_rate,"
                                     "paper_success_rate".split(","))
        self.assertIn("median_min_distance", header)
        self.assertIn("median_roughness", header)
        self.assertEqual(len(rows), 2 * 5 * 2 * 3)
        cells = {(r["formulation"], r["agents"], r["architecture"], r["constraints"]) for r in rows}
        self.assertEqual(len(cells), 60)
        paper = {("2", "decentralized", "soft"): "0.6", ("3", "distributed", "hard"): "90.6",
                 ("4", "distributed", "both"): "99.2", ("4", "decentralized", "soft"): "99.8",
                 ("3", "decentralized", "hard"): "0.0"}
        for r in rows:
            self.assertEqual(r["runs"], "2")
            self.assertLessEqual(int(r["successes"]), 2)
            self.assertAlmostEqual(float(r["success_rate"]), 50.0 * int(r["successes"]))
            key = (r["agents"], r["architecture"], r["constraints"])
            if key in paper:
                self.assertEqual(r["paper_success_rate"], paper[key], key)
            if r["agents"] in ("6", "8"):
                self.assertEqual(r["paper_success_rate"], "")
            self.assertGreater(float(r["median_min_distance"]), 0.0)
        # The thread count does not change the results.
        r = run("experiment", "table1", "--runs", "2", "--jobs", "1", "--agents", "2,3", "--formulation", "robust", "--out", out2)
        self.assertEqual(r.returncode, 0, r.stderr)
        with open(os.path.join(out2, "table1.csv")) as f:
            rows2 = list(csv.DictReader(f))
        self.assertEqual(len(rows2), 12)
        same = [x for x in rows if x["formulation"] == "robust" and x["agents"] in ("2", "3")]
        self.assertEqual(same, rows2)
        self.assertEqual(run("experiment", "table1", "--agents", "5").returncode, 2)
        self.assertEqual(run("experiment", "nonsense").returncode, 2)

    def test_experiment_horizon_and_reference_small(self):
        out = os.path.join(self.dir, "h")
        r = run("experiment", "horizon", "--runs", "2", "--out", out)
        self.assertEqual(r.returncode, 0, r.stderr)
        with open(os.path.join(out, "horizon.csv")) as f:
            rows = list(csv.DictReader(f))
        self.assertEqual([x["prediction_horizon"] for x in rows], ["5", "15", "25"])
        self.assertEqual([x["control_horizon"] for x in rows], ["5", "10", "10"])
        for x in rows:
            self.assertLessEqual(float(x["solve_us_median"]), float(x["solve_us_p99"]))
        out = os.path.join(self.dir, "r")
        r = run("experiment", "reference", "--runs", "2", "--out", out)
        self.assertEqual(r.returncode, 0, r.stderr)
        with open(os.path.join(out, "reference.csv")) as f:
            rows = list(csv.DictReader(f))
        self.assertEqual([(x["scenario"], x["reference"]) for x in rows],
                         [("reference_fig6", "dynamic"), ("reference_fig6", "predefined"),
                          ("reference_obstacle", "dynamic"), ("reference_obstacle", "predefined")])
        for x in rows:
            per = [float(v) for v in x["mean_path_length_per_agent"].split(";")]
            self.assertEqual(len(per), 4)
            self.assertAlmostEqual(sum(per), float(x["mean_total_path_length"]), delta=0.01)

    def test_bench_swarm_json(self):
        out = os.path.join(self.dir, "swarm.json")
        r = run("bench", "swarm", "--agents", "10,40", "--steps", "5", "--warmup", "1", "--json", out)
        self.assertEqual(r.returncode, 0, r.stderr)
        with open(out) as f:
            j = json.load(f)
        self.assertEqual([e["agents"] for e in j["swarm"]], [10, 40])
        for e in j["swarm"]:
            for key in ["step_ms_median", "step_ms_p99", "realtime_factor", "rss_mb", "rss_kb_per_agent", "cpu_us_per_agent"]:
                self.assertGreater(e[key], 0.0, key)
            self.assertLessEqual(e["rss_kb_per_agent"] * e["agents"] / 1024.0, e["rss_mb"])
            self.assertLessEqual(e["step_ms_median"], e["step_ms_p99"])
            self.assertAlmostEqual(e["realtime_factor"], 100.0 / e["step_ms_median"], delta=1e-6 * e["realtime_factor"])
        self.assertEqual(run("bench", "swarm", "--agents", "1").returncode, 2)

    def test_dump_qp(self):
        path = self.write("ok.yaml", GOOD)
        dump = os.path.join(self.dir, "qps.jsonl")
        r = run("run", path, "--out", os.path.join(self.dir, "q"), "--dump-qp", dump)
        self.assertEqual(r.returncode, 0, r.stderr)
        with open(dump) as f:
            lines = [json.loads(x) for x in f if x.strip()]
        self.assertGreaterEqual(len(lines), 42)  # 2 quadcopters x 21 steps, at least one QP each
        self.assertEqual({x["agent"] for x in lines}, {0, 1})
        self.assertEqual(sorted({x["step"] for x in lines}), list(range(21)))
        for q in lines:
            n, m = q["n"], q["m"]
            self.assertEqual(len(q["H"]), n * n)
            self.assertEqual(len(q["A"]) if m else 0, m * n)
            x = q["x"]
            # The solution found satisfies its own bounds and rows (oracle: feasibility).
            for i in range(n):
                lo, hi = q["lb"][i], q["ub"][i]
                self.assertTrue(lo is None or x[i] >= lo - 1e-7, (q["agent"], q["step"], i))
                self.assertTrue(hi is None or x[i] <= hi + 1e-7, (q["agent"], q["step"], i))
            for row in range(m):
                ax = sum(q["A"][row * n + c] * x[c] for c in range(n))
                self.assertLessEqual(ax, q["b"][row] + 1e-6 * max(1.0, abs(q["b"][row])))
        # Invalid input: nothing written, not even the dump.
        bad = self.write("bad.yaml", GOOD.replace("dt: 0.1", "dt: 0"))
        dump2 = os.path.join(self.dir, "never.jsonl")
        self.assertEqual(run("run", bad, "--dump-qp", dump2).returncode, 2)
        self.assertFalse(os.path.exists(dump2))

    def test_plot_files(self):
        out = os.path.join(self.dir, "column")
        r = run("run", os.path.join(SOURCE, "scenarios", "gazebo_column.yaml"), "--out", out, "--plot")
        self.assertEqual(r.returncode, 0, r.stderr)
        for name in ["paths_xy.png", "paths_3d.png", "distances.png", "controls.png", "consensus.png"]:
            p = os.path.join(out, name)
            self.assertTrue(os.path.isfile(p), name)
            with open(p, "rb") as f:
                self.assertEqual(f.read(8), b"\x89PNG\r\n\x1a\n", name)
            self.assertGreater(os.path.getsize(p), 10000, name)
        r = run("plot", os.path.join(self.dir, "nothing_here"))
        self.assertEqual(r.returncode, 2)


if __name__ == "__main__":
    FMPC, SOURCE = sys.argv[1], sys.argv[2]
    unittest.main(argv=[sys.argv[0]] + sys.argv[3:], verbosity=2)
