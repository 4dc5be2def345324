"""Writing one graph to ONNX: dynamic batch axis, ``onnx.checker``, key facts in ``metadata_props``."""

from __future__ import annotations

import contextlib
import io
import warnings
from pathlib import Path

import onnx
import torch

from hypergoal.export.graphs import FULL_PRECISION, GRAPH_IO

DEFAULT_OPSET = 17


def example_inputs(role: str, *, image_shape: tuple[int, int, int], latent_dim: int, proprio_dim: int,
                   proprio_embed_dim: int, batch: int = 2) -> tuple[torch.Tensor, ...]:
    """Inputs of the right dtype and shape for tracing ``role`` (batch 2, so the batch axis is never specialised)."""
    g = torch.Generator().manual_seed(0)
    z = lambda: torch.randn(batch, latent_dim, generator=g)  # noqa: E731
    p = lambda: torch.randn(batch, proprio_embed_dim, generator=g)  # noqa: E731
    if role == "encoder":
        return (torch.randint(0, 256, (batch, *image_shape), dtype=torch.uint8, generator=g),)
    if role == "proprio":
        return (torch.randn(batch, proprio_dim, generator=g),)
    if role == "hypernet":
        return z(), z()
    if role == "hypernet_goal":
        return (z(),)
    return z(), z(), z(), p(), p()


def export_graph(module: torch.nn.Module, role: str, inputs: tuple[torch.Tensor, ...], path: Path, *,
                 opset: int = DEFAULT_OPSET, metadata: dict[str, str], dynamo: bool = False) -> None:
    """Export ``module`` as ``path`` with a dynamic batch axis on every input and output, check it, and store
    ``metadata`` (plus the role) as ``metadata_props``.

    ``dynamo`` picks torch's torch.export-based exporter (slower to export, same graph semantics); the default is
    the TorchScript exporter, which exports these small feed-forward graphs in a fraction of the time.
    """
    in_names, out_names = GRAPH_IO[role]
    with warnings.catch_warnings(), contextlib.redirect_stdout(io.StringIO()):
        warnings.simplefilter("ignore")
        if dynamo:
            batch = torch.export.Dim("batch", min=1, max=65536)
            torch.onnx.export(module, inputs, str(path), input_names=list(in_names), output_names=list(out_names),
                              dynamic_shapes=tuple({0: batch} for _ in inputs), dynamo=True, opset_version=opset,
                              external_data=False, verbose=False)
        else:
            axes = {name: {0: "batch"} for name in (*in_names, *out_names)}
            torch.onnx.export(module, inputs, str(path), input_names=list(in_names), output_names=list(out_names),
                              dynamic_axes=axes, dynamo=False, opset_version=opset, do_constant_folding=True)
    model = onnx.load(str(path))
    onnx.checker.check_model(model)
    del model.metadata_props[:]
    for key, value in {"hypergoal.role": role, **metadata}.items():
        entry = model.metadata_props.add()
        entry.key, entry.value = key, str(value)
    onnx.save(model, str(path))


def graph_io_spec(path: Path) -> dict:
    """Input/output names, shapes (symbolic batch as "batch") and element types of an ONNX file, for the manifest."""
    model = onnx.load(str(path), load_external_data=False)

    def spec(values) -> dict:
        out = {}
        for v in values:
            t = v.type.tensor_type
            dims = [d.dim_param or d.dim_value for d in t.shape.dim]
            out[v.name] = {"shape": dims, "dtype": onnx.helper.tensor_dtype_to_np_dtype(t.elem_type).name}
        return out

    return {"inputs": spec(model.graph.input), "outputs": spec(model.graph.output)}


#: --fp16 stores float32 initializers with at least this many elements (the weight matrices) as float16
FP16_MIN_ELEMENTS = 1024


def store_weights_fp16(path: Path) -> int:
    """Rewrite ``path`` so every float32 initializer of ``FP16_MIN_ELEMENTS`` or more is stored as float16 and
    cast back to float32 by a Cast node in front of its users: the file shrinks by about half, the computation
    stays float32 (onnxruntime folds the casts once, when the session opens). Returns the elements converted."""
    import numpy as np
    from onnx import helper, numpy_helper

    model = onnx.load(str(path))
    graph = model.graph
    kept, casts, converted = [], [], 0
    for init in graph.initializer:
        if (init.data_type != onnx.TensorProto.FLOAT or int(np.prod(init.dims)) < FP16_MIN_ELEMENTS
                or init.name in FULL_PRECISION):
            kept.append(init)
            continue
        half = numpy_helper.from_array(numpy_helper.to_array(init).astype(np.float16), f"{init.name}__fp16")
        kept.append(half)
        casts.append(helper.make_node("Cast", [half.name], [init.name], to=onnx.TensorProto.FLOAT,
                                      name=f"{init.name}__to_fp32"))
        converted += int(np.prod(init.dims))
    del graph.initializer[:]
    graph.initializer.extend(kept)
    nodes = casts + list(graph.node)  # the casts first: the graph stays topologically sorted
    del graph.node[:]
    graph.node.extend(nodes)
    onnx.checker.check_model(model, full_check=True)
    onnx.save(model, str(path))
    return converted
