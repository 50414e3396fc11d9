#!/usr/bin/env python3
"""Convert a TensorFlow.js graph model (model.json + .bin weight shards) to ONNX.

Input: the TF.js "graph-model" format (a JSON file whose `modelTopology` is a
TensorFlow GraphDef in protobuf-JSON form and whose `weightsManifest` describes
the binary weight shards, optionally float16- or uint8/uint16-quantised).
Output: an ONNX model written by tf2onnx (`tf2onnx.convert.from_graph_def`).

Steps: rebuild the GraphDef, fill every Const node from the weight shards
(dequantised, cast to the dtype the node declares), split the fused ops that
only TF.js knows (`_FusedConv2D`, `FusedDepthwiseConv2dNative`, `_FusedMatMul`)
into plain TensorFlow ops, convert, then run TensorFlow and ONNX Runtime on the
same random input and fail when their outputs differ by more than a tolerance.

Needs tensorflow(-cpu), tf2onnx, numpy and onnxruntime. Used by
scripts/fetch_models.sh --detector.
"""

import argparse
import json
import os
import sys

import numpy as np

# Quiet TensorFlow's start-up chatter before it is imported.
os.environ.setdefault("TF_CPP_MIN_LOG_LEVEL", "2")

import tensorflow as tf  # noqa: E402
import tf2onnx  # noqa: E402
from google.protobuf import json_format  # noqa: E402
from tensorflow.core.framework import graph_pb2, node_def_pb2  # noqa: E402
from tensorflow.python.framework import op_def_registry  # noqa: E402

# TF.js manifest dtype names -> numpy storage dtypes.
_STORED = {"float32": np.float32, "int32": np.int32, "bool": np.bool_}
_QUANTISED = {"float16": np.float16, "uint8": np.uint8, "uint16": np.uint16}

# The fused ops TF.js emits, and the plain op each one starts with.
_FUSED_BASE = {
    "_FusedConv2D": "Conv2D",
    "FusedDepthwiseConv2dNative": "DepthwiseConv2dNative",
    "_FusedMatMul": "MatMul",
}
_ACTIVATIONS = {"Relu", "Relu6", "Elu", "Selu", "Sigmoid", "Tanh", "LeakyRelu"}


def read_weights(model_json, model_dir):
    """Return {weight name: numpy array} decoded from the manifest's shards."""
    weights = {}
    for group in model_json.get("weightsManifest", []):
        blob = b""
        for shard in group["paths"]:
            with open(os.path.join(model_dir, shard), "rb") as f:
                blob += f.read()
        offset = 0
        for spec in group["weights"]:
            shape = [int(s) for s in spec["shape"]]
            count = int(np.prod(shape)) if shape else 1
            quant = spec.get("quantization")
            if quant:
                qtype = _QUANTISED.get(quant["dtype"])
                if qtype is None:
                    raise SystemExit(f"unsupported quantisation {quant['dtype']!r} for {spec['name']}")
                raw = np.frombuffer(blob, qtype, count, offset)
                offset += count * np.dtype(qtype).itemsize
                values = raw.astype(np.float32)
                if quant["dtype"] != "float16":  # affine: value = q * scale + min
                    values = values * np.float32(quant["scale"]) + np.float32(quant["min"])
            else:
                stype = _STORED.get(spec["dtype"])
                if stype is None:
                    raise SystemExit(f"unsupported weight dtype {spec['dtype']!r} for {spec['name']}")
                values = np.frombuffer(blob, stype, count, offset).copy()
                offset += count * np.dtype(stype).itemsize
            weights[spec["name"]] = values.reshape(shape)
        if offset != len(blob):
            raise SystemExit(f"weight group {group['paths']}: used {offset} of {len(blob)} bytes")
    return weights


def fill_constants(graph_def, weights):
    """Write the decoded weights into the Const nodes, in the node's own dtype.

    TF.js stores int64 constants as int32 (and float64 as float32), so the
    value is cast to the declared dtype; without it TensorFlow refuses the graph.
    """
    filled = set()
    for node in graph_def.node:
        if node.op != "Const" or node.name not in weights:
            continue
        declared = tf.dtypes.as_dtype(node.attr["dtype"].type).as_numpy_dtype
        value = weights[node.name]
        if np.issubdtype(declared, np.integer) and not np.issubdtype(value.dtype, np.integer):
            value = np.rint(value)
        node.attr["value"].tensor.CopyFrom(tf.make_tensor_proto(value.astype(declared)))
        filled.add(node.name)
    unused = sorted(set(weights) - filled)
    if unused:
        raise SystemExit(f"{len(unused)} weights match no Const node, e.g. {unused[:3]}")


def _copy_known_attrs(src, dst):
    """Copy the attributes of `src` that the op definition of `dst.op` declares."""
    op_def = op_def_registry.get(dst.op)
    for attr in op_def.attr:
        if attr.name in src.attr:
            dst.attr[attr.name].CopyFrom(src.attr[attr.name])


def _plain(name, op, inputs, dtype_attr):
    node = node_def_pb2.NodeDef(name=name, op=op, input=inputs)
    node.attr["T"].CopyFrom(dtype_attr)
    return node


def split_fused(node):
    """Expand one TF.js fused node into a chain of stock TensorFlow nodes.

    The last node of the chain keeps the original name, so consumers are untouched.
    """
    data = [i for i in node.input if not i.startswith("^")]
    control = [i for i in node.input if i.startswith("^")]
    fused = [s.decode() for s in node.attr["fused_ops"].list.s]
    args = data[2:]
    dtype = node.attr["T"]
    if any(op.startswith("FusedBatchNorm") for op in fused):
        raise SystemExit(f"{node.name}: fused batch norm is not supported")

    base = node_def_pb2.NodeDef(name=node.name if not fused else node.name + "/unfused_base",
                                op=_FUSED_BASE[node.op], input=data[:2] + control)
    _copy_known_attrs(node, base)
    chain, current = [base], base.name
    for step, op in enumerate(fused):
        name = node.name if step == len(fused) - 1 else f"{node.name}/unfused_{step}_{op}"
        if op == "BiasAdd":
            bias = _plain(name, "BiasAdd", [current, args.pop(0)], dtype)
            if "data_format" in node.attr and node.op != "_FusedMatMul":
                bias.attr["data_format"].CopyFrom(node.attr["data_format"])
            chain.append(bias)
        elif op == "Prelu":
            # prelu(x) = relu(x) - alpha * relu(-x), in stock ops.
            alpha = args.pop(0)
            neg = _plain(f"{name}/prelu_neg", "Neg", [current], dtype)
            pos = _plain(f"{name}/prelu_pos", "Relu", [current], dtype)
            rneg = _plain(f"{name}/prelu_rneg", "Relu", [neg.name], dtype)
            scaled = _plain(f"{name}/prelu_scaled", "Mul", [alpha, rneg.name], dtype)
            out = _plain(name, "Sub", [pos.name, scaled.name], dtype)
            chain.extend([neg, pos, rneg, scaled, out])
        elif op in _ACTIVATIONS:
            act = _plain(name, op, [current], dtype)
            if op == "LeakyRelu":
                act.attr["alpha"].f = node.attr["leakyrelu_alpha"].f
            chain.append(act)
        else:
            raise SystemExit(f"{node.name}: unsupported fused op {op!r}")
        current = name
    if args:
        raise SystemExit(f"{node.name}: {len(args)} fused arguments left unused")
    return chain


def build_graph(model_json, model_dir):
    topology = model_json["modelTopology"]
    graph_def = json_format.ParseDict(
        {k: v for k, v in topology.items() if k in ("node", "library", "versions")},
        graph_pb2.GraphDef(),
    )
    fill_constants(graph_def, read_weights(model_json, model_dir))
    nodes = []
    for node in graph_def.node:
        nodes.extend(split_fused(node) if node.op in _FUSED_BASE else [node])
    del graph_def.node[:]
    graph_def.node.extend(nodes)
    return graph_def


def _tensor_name(name):
    return name if ":" in name else name + ":0"


def _signature(model_json, graph_def):
    """Input (name, shape) pairs and sorted output names, from the TF.js signature."""
    sig = model_json.get("signature") or {}
    placeholders = {n.name: n for n in graph_def.node if n.op == "Placeholder"}
    inputs = []
    for spec in (sig.get("inputs") or {}).values():
        dims = [int(d.get("size", -1)) for d in spec.get("tensorShape", {}).get("dim", [])]
        inputs.append((_tensor_name(spec["name"]), dims))
    if not inputs:  # fall back to the graph's placeholders
        for name, node in placeholders.items():
            dims = [d.size for d in node.attr["shape"].shape.dim]
            inputs.append((_tensor_name(name), dims))
    outputs = sorted(_tensor_name(spec["name"]) for spec in (sig.get("outputs") or {}).values())
    if not outputs:
        raise SystemExit("the model's signature names no outputs; cannot pick ONNX outputs")
    return inputs, outputs


def run_tensorflow(graph_def, feeds, outputs):
    graph = tf.Graph()
    with graph.as_default():
        tf.compat.v1.import_graph_def(graph_def, name="")
    with tf.compat.v1.Session(graph=graph) as sess:
        return sess.run(outputs, feed_dict=feeds)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("model_json", help="TF.js graph model JSON (its .bin shards beside it)")
    parser.add_argument("output_onnx", help="ONNX file to write")
    parser.add_argument("--opset", type=int, default=13, help="ONNX opset (default 13)")
    parser.add_argument("--input-range", type=float, nargs=2, default=(0.0, 1.0),
                        metavar=("LOW", "HIGH"),
                        help="range of the uniform random check input (default 0 1)")
    parser.add_argument("--tolerance", type=float, default=1e-3,
                        help="largest allowed |TF - ORT| over every output (default 1e-3)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the check input")
    args = parser.parse_args()

    with open(args.model_json) as f:
        model_json = json.load(f)
    if model_json.get("format", "graph-model") != "graph-model":
        raise SystemExit(f"{args.model_json}: format {model_json.get('format')!r}, expected graph-model")
    graph_def = build_graph(model_json, os.path.dirname(os.path.abspath(args.model_json)))
    inputs, outputs = _signature(model_json, graph_def)

    tf2onnx.convert.from_graph_def(
        graph_def,
        input_names=[name for name, _ in inputs],
        output_names=outputs,
        opset=args.opset,
        output_path=args.output_onnx,
    )

    import onnxruntime as ort

    sess = ort.InferenceSession(args.output_onnx, providers=["CPUExecutionProvider"])
    for i in sess.get_inputs():
        print(f"input  {i.name} {i.shape} {i.type}")
    for o in sess.get_outputs():
        print(f"output {o.name} {o.shape} {o.type}")

    rng = np.random.default_rng(args.seed)
    low, high = args.input_range
    feeds = {name: rng.uniform(low, high, [d if d > 0 else 1 for d in dims]).astype(np.float32)
             for name, dims in inputs}
    tf_out = run_tensorflow(graph_def, feeds, outputs)
    ort_out = sess.run(outputs, feeds)
    worst = 0.0
    for name, a, b in zip(outputs, tf_out, ort_out):
        if a.shape != b.shape:
            raise SystemExit(f"{name}: TF shape {a.shape} != ORT shape {b.shape}")
        diff = float(np.max(np.abs(a.astype(np.float64) - b.astype(np.float64)))) if a.size else 0.0
        worst = max(worst, diff)
        print(f"check  {name} max|TF-ORT| = {diff:.3g} (TF range {a.min():.4g}..{a.max():.4g})")
    print(f"check  max|TF-ORT| over all outputs = {worst:.3g} (tolerance {args.tolerance:g})")
    if not worst <= args.tolerance:
        print(f"error: ONNX Runtime differs from TensorFlow by {worst:.3g} > {args.tolerance:g}",
              file=sys.stderr)
        os.remove(args.output_onnx)
        return 1
    print(f"wrote  {args.output_onnx}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
