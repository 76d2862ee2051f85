# Type stub of fmpc.experiment: the paper's Section 4 experiments, as lists of dicts (the CSV rows).
import os
from typing import Any, Optional, Sequence, Union

PathLike = Union[str, os.PathLike[str]]

def table1(
    runs: Optional[int] = None,
    agents: Optional[Sequence[int]] = None,
    formulation: str = "both",
    threads: int = 1,
    out: Optional[PathLike] = None,
) -> list[dict[str, Any]]: ...
def horizon(runs: Optional[int] = None, threads: int = 1, out: Optional[PathLike] = None) -> list[dict[str, Any]]: ...
def reference(runs: Optional[int] = None, threads: int = 1, out: Optional[PathLike] = None) -> list[dict[str, Any]]: ...
