"""Run outputs on disk: ``log.csv`` (one row per control tick), ``summary.json`` and ``compare.json``.

The summary record follows DESIGN.md exactly: :data:`SUMMARY_KEYS` in that order, SI units, JSON types as in
:data:`SUMMARY_TYPES` (non-finite floats become ``null``). Log arrays of any shape are flattened into columns:
a ``(n,)`` array ``t`` is the column ``t``; a ``(n, 3)`` array ``com`` gives ``com_0, com_1, com_2``; a
``(n, a, b)`` array gives ``a * b`` columns in C order. Unknown log keys are handled the same way.
"""

from __future__ import annotations

import dataclasses
import json
import logging
import math
import os
from collections.abc import Iterable, Mapping
from pathlib import Path

import numpy as np

from ..exceptions import InputError

LOGGER = logging.getLogger(__name__)

#: The keys of summary.json, in file order (DESIGN.md).
SUMMARY_KEYS: tuple[str, ...] = (
    "scenario",
    "controller",
    "robot",
    "seed",
    "duration_s",
    "fell",
    "fall_time_s",
    "distance_m",
    "mean_speed_mps",
    "max_swing_foot_error_m",
    "max_com_lateral_dev_m",
    "force_estimate_rmse_N",
    "force_estimate_settle_s",
    "qp_failures",
    "ticks",
    "tick_time_median_s",
    "tick_time_p99_s",
    "realtime_factor",
)

#: JSON type of each summary value: "str", "int", "bool", "float" or "float|null".
SUMMARY_TYPES: dict[str, str] = {
    "scenario": "str",
    "controller": "str",
    "robot": "str",
    "seed": "int",
    "duration_s": "float",
    "fell": "bool",
    "fall_time_s": "float|null",
    "distance_m": "float",
    "mean_speed_mps": "float",
    "max_swing_foot_error_m": "float|null",
    "max_com_lateral_dev_m": "float",
    "force_estimate_rmse_N": "float|null",
    "force_estimate_settle_s": "float|null",
    "qp_failures": "int",
    "ticks": "int",
    "tick_time_median_s": "float|null",
    "tick_time_p99_s": "float|null",
    "realtime_factor": "float|null",
}


# ---------------------------------------------------------------------------------------------- JSON helpers
def to_jsonable(obj):
    """Convert numpy scalars/arrays, tuples, paths, dataclasses and containers to plain JSON values.

    Non-finite floats become ``None`` (JSON has no NaN).

    Raises:
        InputError: a value of a type JSON cannot hold.
    """
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return to_jsonable(dataclasses.asdict(obj))
    if isinstance(obj, Mapping):
        return {str(k): to_jsonable(v) for k, v in obj.items()}
    if isinstance(obj, np.ndarray):
        return to_jsonable(obj.tolist())
    if isinstance(obj, (list, tuple)):
        return [to_jsonable(v) for v in obj]
    if isinstance(obj, (bool, np.bool_)):
        return bool(obj)
    if isinstance(obj, (int, np.integer)):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        val = float(obj)
        return val if math.isfinite(val) else None
    if isinstance(obj, os.PathLike):
        return os.fspath(obj)
    if obj is None or isinstance(obj, str):
        return obj
    raise InputError(f"cannot write a {type(obj).__name__} to JSON: {obj!r}")


def write_json(obj, path: str | os.PathLike) -> Path:
    """Write ``obj`` (converted by :func:`to_jsonable`) as indented JSON, creating parent directories."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "w", encoding="utf-8") as fh:
        json.dump(to_jsonable(obj), fh, indent=2, allow_nan=False)
        fh.write("\n")
    return path


# ---------------------------------------------------------------------------------------------- summary
def _coerce(key: str, val, kind: str):
    if kind == "str":
        if not isinstance(val, str):
            raise InputError(f"summary[{key!r}]={val!r} but should be a str")
        return val
    if kind == "bool":
        if not isinstance(val, (bool, np.bool_)):
            raise InputError(f"summary[{key!r}]={val!r} but should be a bool")
        return bool(val)
    if kind == "int":
        if isinstance(val, (bool, np.bool_)) or not isinstance(val, (int, np.integer)):
            raise InputError(f"summary[{key!r}]={val!r} but should be an int")
        return int(val)
    # float or float|null
    if val is None:
        if kind == "float":
            raise InputError(f"summary[{key!r}] is None but should be a float")
        return None
    if isinstance(val, (bool, np.bool_)) or not isinstance(val, (int, float, np.integer, np.floating)):
        raise InputError(f"summary[{key!r}]={val!r} but should be a number")
    val = float(val)
    return val if math.isfinite(val) else None


def summary_record(summary: Mapping) -> dict:
    """The DESIGN.md summary record of ``summary``: exactly :data:`SUMMARY_KEYS`, in order, with JSON types.

    Extra keys are dropped (logged at debug level).

    Raises:
        InputError: a key is missing or a value has the wrong type.
    """
    missing = [k for k in SUMMARY_KEYS if k not in summary]
    if missing:
        raise InputError(f"summary is missing keys {missing}")
    extra = sorted(set(summary) - set(SUMMARY_KEYS))
    if extra:
        LOGGER.debug("summary keys not in DESIGN.md dropped from summary.json: %s", extra)
    return {k: _coerce(k, summary[k], SUMMARY_TYPES[k]) for k in SUMMARY_KEYS}


def write_summary(summary: Mapping, path: str | os.PathLike) -> Path:
    """Write ``summary.json`` (see :func:`summary_record`)."""
    return write_json(summary_record(summary), path)


def write_compare(summaries: Iterable[Mapping], path: str | os.PathLike) -> Path:
    """Write ``compare.json``: a JSON list of summary records, one per controller."""
    return write_json([summary_record(s) for s in summaries], path)


def read_json(path: str | os.PathLike):
    """Read a JSON file written by this module."""
    with open(path, encoding="utf-8") as fh:
        return json.load(fh)


# ---------------------------------------------------------------------------------------------- log.csv
def flatten_log(log: Mapping[str, np.ndarray]) -> tuple[list[str], np.ndarray]:
    """Flatten per-tick log arrays into named columns.

    Args:
        log: name -> array whose first axis is the tick (all of the same length).

    Returns:
        ``(columns, table)``: the column names and an ``(n_ticks, n_columns)`` float array. Non-numeric arrays
        are skipped with a warning.

    Raises:
        InputError: the arrays have different lengths, or a column name repeats.
    """
    names: list[str] = []
    blocks: list[np.ndarray] = []
    n = None
    for key, val in log.items():
        try:
            arr = np.asarray(val, dtype=float)
        except (TypeError, ValueError):
            LOGGER.warning("log key %r is not numeric: not written to log.csv", key)
            continue
        if arr.ndim == 0:
            raise InputError(f"log[{key!r}] is a scalar but should have one row per tick")
        if n is None:
            n = arr.shape[0]
        elif arr.shape[0] != n:
            raise InputError(f"log[{key!r}] has {arr.shape[0]} rows but log[{names[0]!r}] has {n}")
        if arr.ndim == 1:
            names.append(str(key))
            blocks.append(arr[:, None])
        else:
            flat = arr.reshape(n, -1)
            names.extend(f"{key}_{j}" for j in range(flat.shape[1]))
            blocks.append(flat)
    if len(set(names)) != len(names):
        dup = sorted({c for c in names if names.count(c) > 1})
        raise InputError(f"log columns repeat after flattening: {dup}")
    table = np.hstack(blocks) if blocks else np.zeros((n or 0, 0))
    return names, table


def write_log_csv(log: Mapping[str, np.ndarray], path: str | os.PathLike) -> Path:
    """Write ``log.csv``: a header of column names (see :func:`flatten_log`), then one row per control tick.

    Values are written with 10 significant digits; missing values (NaN) as ``nan``.
    """
    names, table = flatten_log(log)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    np.savetxt(path, table, fmt="%.10g", delimiter=",", header=",".join(names), comments="")
    return path


def read_log_csv(path: str | os.PathLike) -> dict[str, np.ndarray]:
    """Read a ``log.csv`` back as column name -> 1-D float array (flattened names, e.g. ``com_0``)."""
    path = Path(path)
    with open(path, encoding="utf-8") as fh:
        header = fh.readline().strip()
    if not header:
        raise InputError(f"{path} has no header line")
    names = header.split(",")
    table = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    if table.size == 0:
        table = np.zeros((0, len(names)))
    if table.shape[1] != len(names):
        raise InputError(f"{path}: {table.shape[1]} values per row but {len(names)} column names")
    return {name: table[:, j] for j, name in enumerate(names)}


#: the :class:`~momentum_wbc.sim.scenarios.ScenarioConfig` fields written to ``config.json`` (what rebuilds the
#: run's MuJoCo scene for ``momentum-wbc view``)
RUN_CONFIG_FIELDS = (
    "scenario",
    "controller",
    "robot",
    "duration",
    "seed",
    "estimator",
    "physics_dt",
    "push",
    "terrain",
)


def run_config_record(config) -> dict:
    """The JSON record of a run's config: :data:`RUN_CONFIG_FIELDS` (push and terrain as dicts or None)."""
    return to_jsonable({k: getattr(config, k) for k in RUN_CONFIG_FIELDS if hasattr(config, k)})


def write_run(result, out_dir: str | os.PathLike) -> dict[str, Path]:
    """Write a run's ``log.csv``, ``summary.json`` and (if it has one) ``config.json`` into ``out_dir``.

    Args:
        result: a :class:`~momentum_wbc.sim.scenarios.RunResult` (anything with ``log`` and ``summary``).
        out_dir: output directory (created).

    Returns:
        ``{"log": path, "summary": path}`` and ``"config"`` if ``result`` has a ``config``.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = {
        "log": write_log_csv(result.log, out / "log.csv"),
        "summary": write_summary(result.summary, out / "summary.json"),
    }
    if getattr(result, "config", None) is not None:
        paths["config"] = write_json(run_config_record(result.config), out / "config.json")
    return paths


__all__ = [
    "RUN_CONFIG_FIELDS",
    "SUMMARY_KEYS",
    "SUMMARY_TYPES",
    "flatten_log",
    "read_json",
    "read_log_csv",
    "run_config_record",
    "summary_record",
    "to_jsonable",
    "write_compare",
    "write_json",
    "write_log_csv",
    "write_run",
    "write_summary",
]
