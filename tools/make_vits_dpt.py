#!/usr/bin/env python3
"""Writes a random-weight ViT-S/14 + DPT-style depth model as ONNX, for benchmarking the
backends on a real architecture (no trained weights, no download).

Architecture, as Depth Anything V2 Small: patch embedding Conv 14×14/14 to 384 channels,
learned position embedding, 12 pre-norm transformer blocks (6 heads, MLP 1536, GELU), then
a DPT-like head: tokens back to a 384×(H/14)×(W/14) map, 3×3 convs with two ×2 upsamplings,
a final upsampling to the input size and ReLU (relative disparity). Input `image`
[1, 3, H, W] with dynamic H, W (multiples of 14); output `depth` [1, H, W]. ~22 M weights.

    pip install onnx numpy
    python3 tools/make_vits_dpt.py vits_dpt.onnx
"""
import sys

import numpy as np
import onnx
from onnx import TensorProto, helper, numpy_helper

DIM, HEADS, DEPTH, MLP, PATCH = 384, 6, 12, 1536, 14
rng = np.random.default_rng(0)
nodes, inits = [], []
counter = [0]


def name(p):
    counter[0] += 1
    return f"{p}_{counter[0]}"


def weight(shape, scale=0.02):
    n = name("w")
    inits.append(numpy_helper.from_array((rng.standard_normal(shape) * scale).astype(np.float32), n))
    return n


def const(values, dtype=np.int64):
    n = name("c")
    inits.append(numpy_helper.from_array(np.asarray(values, dtype=dtype), n))
    return n


def op(kind, inputs, **attrs):
    out = name(kind.lower())
    nodes.append(helper.make_node(kind, inputs, [out], **attrs))
    return out


def layernorm(x):
    return op("LayerNormalization", [x, const(np.ones(DIM), np.float32),
                                     const(np.zeros(DIM), np.float32)], axis=-1, epsilon=1e-6)


def gelu(x):
    inner = op("Div", [x, const(np.sqrt(2.0), np.float32)])
    return op("Mul", [op("Mul", [x, const(0.5, np.float32)]), op("Add", [op("Erf", [inner]), const(1.0, np.float32)])])


def linear(x, n_in, n_out):
    return op("Add", [op("MatMul", [x, weight([n_in, n_out])]), const(np.zeros(n_out), np.float32)])


def block(x):
    h = layernorm(x)
    qkv = linear(h, DIM, 3 * DIM)  # [1, N, 3·D]
    qkv = op("Reshape", [qkv, const([1, -1, 3, HEADS, DIM // HEADS])])
    qkv = op("Transpose", [qkv], perm=[2, 0, 3, 1, 4])  # [3, 1, heads, N, d]
    q, k, v = (op("Gather", [qkv, const(i)], axis=0) for i in range(3))
    att = op("MatMul", [q, op("Transpose", [k], perm=[0, 1, 3, 2])])
    att = op("Softmax", [op("Mul", [att, const((DIM // HEADS) ** -0.5, np.float32)])], axis=-1)
    o = op("Transpose", [op("MatMul", [att, v])], perm=[0, 2, 1, 3])
    o = linear(op("Reshape", [o, const([1, -1, DIM])]), DIM, DIM)
    x = op("Add", [x, o])
    m = linear(gelu(linear(layernorm(x), DIM, MLP)), MLP, DIM)
    return op("Add", [x, m])


def conv(x, c_in, c_out, k=3):
    return op("Conv", [x, weight([c_out, c_in, k, k], (2.0 / (c_in * k * k)) ** 0.5), const(np.zeros(c_out), np.float32)],
              pads=[k // 2] * 4)


def up2(x):
    return op("Resize", [x, "", const([1, 1, 2, 2], np.float32)], mode="linear")


shape = op("Shape", ["image"])
hw = op("Slice", [shape, const([2]), const([4])])
grid = op("Div", [hw, const([PATCH, PATCH])])
x = op("Conv", ["image", weight([DIM, 3, PATCH, PATCH]), const(np.zeros(DIM), np.float32)],
       kernel_shape=[PATCH, PATCH], strides=[PATCH, PATCH])  # [1, D, h, w]
tokens = op("Transpose", [op("Reshape", [x, const([1, DIM, -1])])], perm=[0, 2, 1])  # [1, N, D]
x = op("Add", [tokens, weight([1, 1, DIM])])
for _ in range(DEPTH):
    x = block(x)
x = layernorm(x)
fmap = op("Reshape", [op("Transpose", [x], perm=[0, 2, 1]),
                      op("Concat", [const([1, DIM]), grid], axis=0)])  # [1, D, h, w]
y = op("Relu", [conv(fmap, DIM, 256)])
y = op("Relu", [conv(up2(y), 256, 128)])
y = op("Relu", [conv(up2(y), 128, 64)])
y = conv(y, 64, 1)
full = op("Concat", [const([1, 1]), hw], axis=0)
y = op("Resize", [y, "", "", full], mode="linear")
y = op("Relu", [y])
nodes.append(helper.make_node("Squeeze", [y, const([1])], ["depth"]))

graph = helper.make_graph(
    nodes, "vits14_dpt_random",
    [helper.make_tensor_value_info("image", TensorProto.FLOAT, [1, 3, "height", "width"])],
    [helper.make_tensor_value_info("depth", TensorProto.FLOAT, [1, "height", "width"])],
    inits,
)
model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", 17)], producer_name="agrivln-tools")
model.ir_version = 8
onnx.checker.check_model(model)
onnx.save(model, sys.argv[1] if len(sys.argv) > 1 else "vits_dpt.onnx")
params = sum(int(np.prod(t.dims)) for t in inits)
print(f"wrote {sys.argv[1] if len(sys.argv) > 1 else 'vits_dpt.onnx'}: {params / 1e6:.1f} M weights")
