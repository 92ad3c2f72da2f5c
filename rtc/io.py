"""Writing results atomically: a reader never sees a half-written file."""

from __future__ import annotations

import csv
import json
import os
import secrets
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import IO, Any

import numpy as np


@contextmanager
def atomic_path(path: str | Path, *, suffix: str = ".tmp") -> Iterator[Path]:
    """Yield a fresh temporary path beside ``path``; rename it into place on success.

    The temporary file exists (empty, mode 0666 less the umask) when the block starts;
    if the block raises it is removed and ``path`` is untouched. ``suffix`` lets
    writers that infer a format from the name (e.g. ``.mp4``) see the right one.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    while True:
        tmp = path.with_name(f".{path.name}.{secrets.token_hex(6)}{suffix}")
        try:
            os.close(os.open(tmp, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o666))
            break
        except FileExistsError:
            continue
    try:
        yield tmp
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def atomic_write(path: str | Path, write: Callable[[IO], None], *, mode: str = "w") -> Path:
    """Write ``path`` through ``write(file)`` into a temporary file, then rename it into place."""
    with atomic_path(path) as tmp:
        with open(tmp, mode, **({"newline": ""} if "b" not in mode else {})) as f:
            write(f)
    return Path(path)


def _jsonable(obj: Any) -> Any:
    if isinstance(obj, dict):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return _jsonable(obj.tolist())
    if isinstance(obj, (np.floating, float)):
        v = float(obj)
        return v if np.isfinite(v) else None
    if isinstance(obj, np.integer):
        return int(obj)
    return obj


def write_json(path: str | Path, data: Any) -> Path:
    """Atomically write ``data`` as indented JSON (NaN and inf become null)."""
    return atomic_write(path, lambda f: (json.dump(_jsonable(data), f, indent=2), f.write("\n")))


def write_text(path: str | Path, text: str) -> Path:
    """Atomically write a text file."""
    return atomic_write(path, lambda f: f.write(text))


def write_log(directory: str | Path, log, *, name: str = "log") -> tuple[Path, Path]:
    """Write ``log`` as ``name.csv`` (one column per quantity) and ``name.json`` (metadata).

    Returns the two paths.
    """
    directory = Path(directory)
    cols = log.columns()
    names = list(cols)
    data = np.column_stack([cols[k] for k in names])

    def write_csv(f: IO) -> None:
        w = csv.writer(f)
        w.writerow(names)
        for row in data:
            w.writerow([repr(float(v)) for v in row])

    csv_path = atomic_write(directory / f"{name}.csv", write_csv)
    meta = {**log.meta, "rows": len(log), "columns": names,
            "units": {"t": "s", "q": "rad", "qd": "rad/s", "r": "rad", "e": "rad", "tau": "N m",
                      "tau_dist": "N m", "base_heave": "m", "base_roll/pitch/yaw": "rad"}}
    json_path = write_json(directory / f"{name}.json", meta)
    return csv_path, json_path
