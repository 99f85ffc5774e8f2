#!/usr/bin/env python3
"""Writes tiny ONNX models whose outputs have exactly the YOLO output layouts the yolo detector decodes.

Usage: make_onnx_models.py OUT_DIR

Every model takes images [1, 3, 64, 64] and ignores their content: GlobalAveragePool -> 1x1 Conv with zero
weights whose bias holds the wanted output values -> Reshape to the layout. (OpenCV 4.6 DNN imports these
ops at opset 11; a bare Constant output is not a network it can run.) The outputs encode the same four
boxes, given here in network-input pixels (cx, cy, w, h) with 3 classes:

  A  (20, 31, 20, 20)  class 1  confidence 0.9
  B  (48, 40, 16,  8)  class 2  confidence 0.6
  C  (21, 31, 20, 20)  class 1  confidence 0.8   (a near duplicate of A: NMS must drop it)
  D  (40, 24, 10, 10)  class 0  confidence 0.1   (below a 0.25 threshold; its objectness alone is 0.5)

Models:
  v5_rows.onnx        output [1, 100, 8]: rows (cx, cy, w, h, objectness, 3 class scores); YOLOv5.
  v7_decoded.onnx     output [1, 100, 8] as above plus the three raw heads, as a YOLOv7 export with the grid
                      decode returns them.
  v7_raw.onnx         three raw heads [1, 3, H, W, 8] of logits for strides 8, 16, 32 (grids 8, 4, 2) with the
                      YOLOv7 P5 default anchors; output names in reverse stride order, to check that the
                      decoder sorts the heads by grid size.
  v8.onnx             output [1, 7, 100]: columns (cx, cy, w, h, 3 class scores); YOLOv8.
  fixed_input_64.onnx a model that only runs at 64x64 (Reshape of the input), to test input-size errors.
Deterministic: no randomness.
"""

import math
import os
import sys

import numpy as np
import onnx
from onnx import TensorProto, helper, numpy_helper

INPUT_SIZE = 64
NUM_CLASSES = 3
NUM_ROWS = 100
OPSET = 11

# (cx, cy, w, h, class, objectness, class score): confidence = objectness * class score.
BOXES = [
    (20.0, 31.0, 20.0, 20.0, 1, 0.9, 1.0),  # A
    (48.0, 40.0, 16.0, 8.0, 2, 1.0, 0.6),  # B
    (21.0, 31.0, 20.0, 20.0, 1, 0.8, 1.0),  # C
    (40.0, 24.0, 10.0, 10.0, 0, 0.5, 0.2),  # D
]

# The YOLOv7 P5 anchors (w, h) in input pixels for strides 8, 16, 32.
ANCHORS = [[(12, 16), (19, 36), (40, 28)], [(36, 75), (76, 55), (72, 146)], [(142, 110), (192, 243), (459, 401)]]
STRIDES = [8, 16, 32]
# Which (head, anchor) encodes each box in the raw-head model.
RAW_PLACEMENT = [(0, 0), (1, 0), (0, 1), (2, 0)]
# Logit of "nothing here": sigmoid(-20) ~ 2e-9.
EMPTY_LOGIT = -20.0


def logit(p):
    p = min(max(p, 1e-6), 1.0 - 1e-6)
    return math.log(p / (1.0 - p))


def rows_array():
    rows = np.zeros((NUM_ROWS, 5 + NUM_CLASSES), np.float32)
    for i, (cx, cy, w, h, cls, obj, score) in enumerate(BOXES):
        rows[i, :4] = (cx, cy, w, h)
        rows[i, 4] = obj
        rows[i, 5 + cls] = score
    return rows


def v8_array():
    columns = np.zeros((4 + NUM_CLASSES, NUM_ROWS), np.float32)
    for i, (cx, cy, w, h, cls, obj, score) in enumerate(BOXES):
        columns[:4, i] = (cx, cy, w, h)
        columns[4 + cls, i] = obj * score
    return columns


def raw_heads():
    heads = []
    for stride in STRIDES:
        grid = INPUT_SIZE // stride
        head = np.zeros((3, grid, grid, 5 + NUM_CLASSES), np.float32)
        head[..., 4] = EMPTY_LOGIT
        head[..., 5:] = EMPTY_LOGIT
        heads.append(head)
    for (cx, cy, w, h, cls, obj, score), (level, anchor) in zip(BOXES, RAW_PLACEMENT):
        stride = STRIDES[level]
        gx, gy = int(cx // stride), int(cy // stride)
        # xy = (2 s - 0.5 + cell) * stride  ->  s = (xy / stride - cell + 0.5) / 2
        sx = (cx / stride - gx + 0.5) / 2.0
        sy = (cy / stride - gy + 0.5) / 2.0
        # wh = (2 s)^2 * anchor  ->  s = sqrt(wh / anchor) / 2
        aw, ah = ANCHORS[level][anchor]
        sw = math.sqrt(w / aw) / 2.0
        sh = math.sqrt(h / ah) / 2.0
        cell = heads[level][anchor, gy, gx]
        cell[:4] = (logit(sx), logit(sy), logit(sw), logit(sh))
        cell[4] = logit(obj)
        cell[5 + cls] = logit(score)
    return [h[np.newaxis] for h in heads]


def constant_outputs_model(outputs, path):
    """outputs: list of (name, numpy array with a leading batch dimension of 1)."""
    images = helper.make_tensor_value_info("images", TensorProto.FLOAT, [1, 3, INPUT_SIZE, INPUT_SIZE])
    nodes = [helper.make_node("GlobalAveragePool", ["images"], ["pooled"])]
    initializers = []
    graph_outputs = []
    for name, values in outputs:
        channels = int(values.size)
        initializers += [
            numpy_helper.from_array(np.zeros((channels, 3, 1, 1), np.float32), name + "_weight"),
            numpy_helper.from_array(values.reshape(-1).astype(np.float32), name + "_bias"),
            numpy_helper.from_array(np.array(values.shape, np.int64), name + "_shape"),
        ]
        nodes += [
            helper.make_node("Conv", ["pooled", name + "_weight", name + "_bias"], [name + "_flat"], kernel_shape=[1, 1]),
            helper.make_node("Reshape", [name + "_flat", name + "_shape"], [name]),
        ]
        graph_outputs.append(helper.make_tensor_value_info(name, TensorProto.FLOAT, list(values.shape)))
    graph = helper.make_graph(nodes, os.path.basename(path), [images], graph_outputs, initializers)
    model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", OPSET)])
    onnx.checker.check_model(model)
    onnx.save(model, path)


def fixed_input_model(path):
    images = helper.make_tensor_value_info("images", TensorProto.FLOAT, [1, 3, INPUT_SIZE, INPUT_SIZE])
    flat = 3 * INPUT_SIZE * INPUT_SIZE
    shape = numpy_helper.from_array(np.array([1, flat // 8, 8], np.int64), "shape")
    output = helper.make_tensor_value_info("output", TensorProto.FLOAT, [1, flat // 8, 8])
    graph = helper.make_graph([helper.make_node("Reshape", ["images", "shape"], ["output"])], "fixed", [images],
                              [output], [shape])
    model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", OPSET)])
    onnx.checker.check_model(model)
    onnx.save(model, path)


def main():
    if len(sys.argv) != 2:
        sys.exit("usage: make_onnx_models.py OUT_DIR")
    out = sys.argv[1]
    os.makedirs(out, exist_ok=True)
    heads = raw_heads()
    constant_outputs_model([("output", rows_array()[np.newaxis])], os.path.join(out, "v5_rows.onnx"))
    constant_outputs_model([("output", rows_array()[np.newaxis])] +
                           [("raw%d" % i, head) for i, head in enumerate(heads)], os.path.join(out, "v7_decoded.onnx"))
    constant_outputs_model([("head_stride32", heads[2]), ("head_stride16", heads[1]), ("head_stride8", heads[0])],
                           os.path.join(out, "v7_raw.onnx"))
    constant_outputs_model([("output0", v8_array()[np.newaxis])], os.path.join(out, "v8.onnx"))
    fixed_input_model(os.path.join(out, "fixed_input_64.onnx"))


if __name__ == "__main__":
    main()
