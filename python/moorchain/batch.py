"""Batches of load cases from a manifest (a base scene and overrides by dotted key), on one
machine or a Dask cluster.

``run(manifest, out)`` runs every case as ``chain batch`` does (threads in this process);
``run(manifest, out, client=client)`` makes each case one task of a Dask distributed
``Client``: a ``LocalCluster`` on a laptop, dask-jobqueue's ``SLURMCluster`` on a cluster
(the workers need the package and a file system shared with the client for ``out``; see
docs/python.md). Either way each case runs into ``out/<case id>/``, finished cases are
skipped (a killed worker's case, unfinished, runs again where Dask retries it), and
``out/cases.csv`` gets one row per case; the rows are returned as dicts with its columns.
"""

from __future__ import annotations

import json
import os
from typing import Any, Dict, List, Optional, Union

from . import _moorchain

__all__ = ["run", "cases", "RESULT_COLUMNS"]

RESULT_COLUMNS: List[str] = list(_moorchain.RESULT_COLUMNS)


def cases(manifest: Union[str, os.PathLike]) -> List[Dict[str, Any]]:
    """The manifest's cases: index, id and name each. ``ValueError`` names what is wrong."""
    return [
        {"index": i, "id": c, "name": n}
        for i, c, n in _moorchain.batch_cases(os.path.abspath(os.fspath(manifest)))
    ]


def _run_case(manifest: str, index: int, out: str) -> str:
    # A task of its own: what a Dask worker runs (importing the package there).
    from moorchain import _moorchain as native

    return native.run_case(manifest, index, out)


def _row(text: str) -> Dict[str, Any]:
    raw = json.loads(text)
    row: Dict[str, Any] = {
        "id": raw["id"],
        "name": raw["name"],
        "status": raw["status"],
        "error": raw["error"],
        "wall_time_s": raw["wall_time_s"],
    }
    for key, value in raw["overrides"]:
        row[key] = value
    for column, value in zip(RESULT_COLUMNS, raw["results"]):
        row[column] = value
    return row


def run(
    manifest: Union[str, os.PathLike],
    out: Union[str, os.PathLike],
    client: Any = None,
    jobs: Optional[int] = None,
    retries: int = 3,
) -> List[Dict[str, Any]]:
    """Runs the manifest's cases into ``out`` and writes ``out/cases.csv``; returns its
    rows (dicts with its columns: id, name, status, error, wall_time_s, the overridden
    keys, the results). With ``client`` (a ``dask.distributed.Client``) each case is a
    task, retried up to ``retries`` times if its worker is lost; without, the cases run on
    ``jobs`` threads here (default: the machine's cores)."""
    manifest = os.path.abspath(os.fspath(manifest))
    out = os.path.abspath(os.fspath(out))
    if client is None:
        texts = _moorchain.run_batch(manifest, out, jobs)
    else:
        os.makedirs(out, exist_ok=True)
        listed = _moorchain.batch_cases(manifest)
        futures = [
            client.submit(
                _run_case,
                manifest,
                index,
                out,
                key=f"moorchain-case-{case_id}",
                pure=False,
                retries=retries,
            )
            for index, case_id, _ in listed
        ]
        texts = client.gather(futures)
        with open(os.path.join(out, "cases.csv"), "w", encoding="utf-8") as f:
            f.write(_moorchain.cases_csv(manifest, list(texts)))
    return [_row(t) for t in texts]
