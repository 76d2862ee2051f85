"""The paper's Section 4 experiments (`fmpc experiment`), as lists of dicts: the CSV's rows.

Each runs its batch of independent simulations on `threads` C++ threads with the GIL released;
results do not depend on the thread count. `out` (a folder) also keeps the CSV there.
"""

import csv
import io

from . import _fmpc

_TABLE1_AGENTS = (2, 3, 4, 6, 8)
_FORMULATIONS = ("paper", "robust", "both")


def _value(text):
    if text == "":
        return None
    for kind in (int, float):
        try:
            return kind(text)
        except ValueError:
            pass
    return text


def _rows(csv_text):
    return [{k: _value(v) for k, v in row.items()} for row in csv.DictReader(io.StringIO(csv_text))]


def _runs(runs):
    if runs is None:
        return 0
    if not isinstance(runs, int) or isinstance(runs, bool) or runs < 1:
        raise ValueError(f"runs: {runs!r} must be an int >= 1 (or None: the experiment's default)")
    return runs


def _threads(threads):
    if not isinstance(threads, int) or isinstance(threads, bool) or not 1 <= threads <= 1024:
        raise ValueError(f"threads: {threads!r} must be an int in [1, 1024]")
    return threads


def table1(runs=None, agents=None, formulation="both", threads=1, out=None):
    """Table 1 of the paper: evasion success by constraint type and architecture.

    runs: runs per cell (None: 1000, as the paper); agents: a list of 2, 3, 4, 6, 8 (None: all);
    formulation: "paper", "robust" or "both". Returns one dict per cell with the keys of
    table1.csv: formulation, agents, architecture, constraints, runs, successes, success_rate [%],
    paper_success_rate [%] (None where the paper has none), collision_free_rate, converged_rate,
    median_min_distance [m], median_roughness [m/s], median_time [s], median_final_error [m].
    """
    if agents is None:
        agents = list(_TABLE1_AGENTS)
    agents = list(agents)
    for a in agents:
        if a not in _TABLE1_AGENTS:
            raise ValueError(f"agents: {a!r} is not one of 2, 3, 4, 6, 8 (scenarios/table1_N.yaml)")
    if formulation not in _FORMULATIONS:
        raise ValueError(f"formulation: {formulation!r} is not one of paper | robust | both")
    forms = [] if formulation == "both" else [formulation]
    _, text = _fmpc._experiment("table1", _runs(runs), agents, forms, _threads(threads), out)
    return _rows(text)


def horizon(runs=None, threads=1, out=None):
    """The prediction-horizon study (Hp 5, 15, 25 on the column scenario); runs per Hp (None: 100).

    Returns one dict per horizon with the keys of horizon.csv (solve times [us], distances [m]).
    """
    _, text = _fmpc._experiment("horizon", _runs(runs), [], [], _threads(threads), out)
    return _rows(text)


def reference(runs=None, threads=1, out=None):
    """Dynamic (Eq. 11) against predefined (Eq. 33) references; runs per case (None: 100).

    Returns one dict per case with the keys of reference.csv (path lengths [m], times [s]).
    """
    _, text = _fmpc._experiment("reference", _runs(runs), [], [], _threads(threads), out)
    return _rows(text)
