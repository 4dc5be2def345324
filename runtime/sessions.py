"""onnxruntime sessions as the runtime opens them: CPU, a fixed number of threads, full graph optimisation."""

from __future__ import annotations

from pathlib import Path

import onnxruntime as ort

from hypergoal.manifest import BundleError

#: one intra-op thread is the most stable on a small robot computer (two can be slower when the other core is busy)
DEFAULT_THREADS = 1


def open_session(path: Path, threads: int = DEFAULT_THREADS, batch: int | None = None) -> ort.InferenceSession:
    """An InferenceSession for ``path`` on the CPU with ``threads`` intra-op threads and no inter-op pool.

    ``batch`` fixes the graphs' dynamic "batch" axis for this session (the file is untouched): with static shapes
    onnxruntime folds the shape arithmetic away (the full variant's hypernetwork: 1,857 -> 1,316 nodes at batch 1).
    """
    options = ort.SessionOptions()
    if batch is not None:
        options.add_free_dimension_override_by_name("batch", batch)
    options.intra_op_num_threads = threads
    options.inter_op_num_threads = 1
    options.execution_mode = ort.ExecutionMode.ORT_SEQUENTIAL
    options.graph_optimization_level = ort.GraphOptimizationLevel.ORT_ENABLE_ALL
    options.log_severity_level = 3
    try:
        return ort.InferenceSession(str(path), options, providers=["CPUExecutionProvider"])
    except Exception as err:  # onnxruntime raises its own Fail/InvalidGraph types
        raise BundleError(f"onnxruntime cannot load {path} ({type(err).__name__}); re-export the bundle.") from err
