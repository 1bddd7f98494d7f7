"""Results written as the run goes: CSV (readable anywhere) and a compact binary file
(float64 rows, little-endian, column names in the JSON beside it), plus the scenario and
the versions of everything that produced them.  Rows are flushed in blocks, so after a
failure everything up to the last completed step is on disk and readable."""
from __future__ import annotations

import csv
import json
import platform
import sys
from pathlib import Path

import numpy as np


def peak_rss_mib() -> float:
    """Peak resident set size of this process [MiB]: ``VmHWM`` of /proc/self/status where
    there is one, else ``getrusage(RUSAGE_SELF).ru_maxrss``.  On Linux ru_maxrss of a
    process started by fork + exec is at least its parent's peak at the fork (the kernel
    keeps the larger of the two across exec; measured: a child of a 226 MiB parent
    reports 226 MiB while its own peak is 11 MiB), so a worker's own peak is VmHWM."""
    import resource
    try:
        with open("/proc/self/status") as status:
            for line in status:
                if line.startswith("VmHWM:"):
                    return int(line.split()[1]) / 2**10
    except OSError:
        pass
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    return rss / 2**20 if sys.platform == "darwin" else rss / 2**10


def software_versions() -> dict:
    import fmpy
    import scipy
    versions = {"python": sys.version.split()[0], "numpy": np.__version__, "scipy": scipy.__version__,
                "fmpy": fmpy.__version__, "platform": platform.platform()}
    try:
        from importlib.metadata import version
        versions["railcosim"] = version("railcosim")
        versions["pythonfmu"] = version("pythonfmu")
    except Exception:  # pragma: no cover - not installed as a distribution
        pass
    versions.update(source_identity())
    return versions


def source_identity() -> dict:
    """Which code ran: the hash of the component sources (the ``railcosim_<hash>`` name
    their FMUs bundle them under) and, in a git checkout, the commit and whether the
    working tree differed from it."""
    import subprocess

    from fmus.fmi.fmu_build import PACKAGE_DIR, bundle_tag
    out: dict = {"fmus_sources": bundle_tag(PACKAGE_DIR)}
    root = PACKAGE_DIR.parent
    try:
        commit = subprocess.run(["git", "rev-parse", "HEAD"], cwd=root, capture_output=True,
                                text=True, timeout=10)
        if commit.returncode == 0:
            dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"],
                                   cwd=root, capture_output=True, text=True, timeout=10)
            out["git_commit"] = commit.stdout.strip()
            out["git_dirty"] = bool(dirty.stdout.strip())
    except (OSError, subprocess.SubprocessError):
        pass                      # not a checkout, or no git: the source hash says it
    return out


class ResultWriter:
    def __init__(self, directory, columns: list[str], units: dict, metadata: dict,
                 flush_every: int = 200):
        self.directory = Path(directory)
        self.directory.mkdir(parents=True, exist_ok=True)
        self.columns = list(columns)
        self.flush_every = int(flush_every)
        self._csv_handle = (self.directory / "results.csv").open("w", newline="")
        self._csv = csv.writer(self._csv_handle)
        # the CSV header carries the unit of every column: "name (unit)"
        self._csv.writerow([f"{c} ({units[c]})" if units.get(c) else c for c in self.columns])
        self._binary = (self.directory / "results.f64").open("wb")
        self._rows: list[np.ndarray] = []
        self.rows_written = 0
        self.metadata = dict(metadata)
        self.metadata.update({"columns": self.columns, "units": [units.get(c, "") for c in self.columns],
                              "binary_format": "float64 little-endian rows, len(columns) per row",
                              "versions": software_versions(), "status": "running"})
        self._write_metadata()

    def _write_metadata(self) -> None:
        (self.directory / "results.json").write_text(json.dumps(self.metadata, indent=2, default=str))

    def write(self, row: np.ndarray) -> None:
        """Queue a row; every ``flush_every`` rows go to both files together (so the CSV
        and the binary file always hold the same rows)."""
        self._rows.append(np.asarray(row, dtype="<f8"))
        self.rows_written += 1
        if len(self._rows) >= self.flush_every:
            self.flush()

    def flush(self) -> None:
        if self._rows:
            block = np.array(self._rows)
            self._rows = []
            text = "\n".join(",".join(map(repr, values)) for values in block.tolist())
            self._csv_handle.write(text + "\n")
            self._binary.write(block.tobytes())
        self._csv_handle.flush()
        self._binary.flush()

    def close(self, status: str = "completed", error: str | None = None) -> None:
        self.flush()
        self._csv_handle.close()
        self._binary.close()
        self.metadata["status"] = status
        self.metadata["rows"] = self.rows_written
        if error:
            self.metadata["error"] = error
        self._write_metadata()


def read_results(directory) -> dict:
    """Read a (complete or partial) result folder: column name -> 1-D array."""
    directory = Path(directory)
    meta = json.loads((directory / "results.json").read_text())
    data = np.fromfile(directory / "results.f64", dtype="<f8")
    n = len(meta["columns"])
    data = data[: (data.size // n) * n].reshape(-1, n)
    return {name: data[:, i] for i, name in enumerate(meta["columns"])} | {"_metadata": meta}
