"""onnxruntime sessions as the runtime opens them: CPU, a fixed number of threads, full graph optimisation.

A bundle's graph is read once: its bytes are checked against the sha256 of the verified digest list and those same
bytes are handed to onnxruntime, so a file swapped on disk between the check and the load is never run.
"""

from __future__ import annotations

import hashlib
from pathlib import Path

import onnxruntime as ort

from hypergoal.digests import DIGESTS_NAME
from hypergoal.manifest import BundleError, Manifest

#: one intra-op thread is the most stable on a small robot computer (two can be slower when the other core is busy)
DEFAULT_THREADS = 1


def read_graph(path: Path, sha256: str | None = None) -> bytes:
    """The bytes of the ONNX file ``path``, read once; with ``sha256`` (hex) they must match it (BundleError)."""
    try:
        data = Path(path).read_bytes()
    except OSError as err:
        raise BundleError(f"cannot read the graph {path} ({err.strerror or type(err).__name__}); copy the whole "
                          f"bundle folder again or re-export it.") from None
    if sha256 is not None and hashlib.sha256(data).hexdigest() != sha256:
        raise BundleError(f"{path} does not match the sha256 in {DIGESTS_NAME} (changed since the bundle was "
                          f"verified); copy the bundle again or re-export it.")
    return data


def open_session(path: Path, threads: int = DEFAULT_THREADS, batch: int | None = None, *,
                 sha256: str | None = None) -> ort.InferenceSession:
    """An InferenceSession for ``path`` on the CPU with ``threads`` intra-op threads and no inter-op pool.

    The file is read once (:func:`read_graph`, checked against ``sha256`` when given) and onnxruntime loads those
    bytes, never the path. ``batch`` fixes the graphs' dynamic "batch" axis for this session (the file is
    untouched): with static shapes onnxruntime folds the shape arithmetic away (the full variant's hypernetwork:
    1,857 -> 1,316 nodes at batch 1).
    """
    data = read_graph(path, sha256)
    options = ort.SessionOptions()
    if batch is not None:
        options.add_free_dimension_override_by_name("batch", batch)
    options.intra_op_num_threads = threads
    options.inter_op_num_threads = 1
    options.execution_mode = ort.ExecutionMode.ORT_SEQUENTIAL
    options.graph_optimization_level = ort.GraphOptimizationLevel.ORT_ENABLE_ALL
    options.log_severity_level = 3
    try:
        return ort.InferenceSession(data, options, providers=["CPUExecutionProvider"])
    except Exception as err:  # onnxruntime raises its own Fail/InvalidGraph types
        raise BundleError(f"onnxruntime cannot load {path} ({type(err).__name__}); re-export the bundle.") from err


def open_graph(manifest: Manifest, role: str, threads: int = DEFAULT_THREADS,
               batch: int | None = None) -> ort.InferenceSession:
    """The session of the bundle's ``role`` graph, its bytes checked against the digest the manifest was verified
    with (unchecked only for a manifest read with ``verify=False``)."""
    file = manifest.doc.graphs[role].file
    sha256 = None if manifest.digests is None else manifest.digests[file]
    return open_session(manifest.graph_path(role), threads, batch, sha256=sha256)
