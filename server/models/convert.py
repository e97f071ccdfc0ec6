"""TFLite -> ONNX conversion of the BlazePose models; runs only inside the throwaway build venv.

This file is executed as a script by `server.models.build` with the build venv's Python (it needs
tensorflow-cpu, tf2onnx, ai-edge-litert and onnxruntime, none of which the server installs), so it
imports nothing from the `server` package. Steps per model:

1. The person detector stores most weights as sparse tensors fed through DENSIFY ops, which tf2onnx
   cannot convert. The LiteRT interpreter computes those dense tensors (they depend on no input); we
   write them back into the flatbuffer as constant buffers and drop the DENSIFY ops.
2. `tf2onnx` converts the dense TFLite file to ONNX. A landmark model is written twice: with its
   heatmap output (`*_heatmap.onnx`, for heatmap refinement) and, cut from that graph, without it
   (the default: onnxruntime computes every output a graph has, and the heatmap costs 5-9 %).
3. Both files run on the same seeded inputs (LiteRT vs onnxruntime); the largest absolute difference
   per output is written to the report, and the build fails past a tolerance.

Usage: python convert.py SRC_DIR OUT_DIR REPORT.json
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
import onnx
import onnx.utils
import onnxruntime as ort
from ai_edge_litert import schema_py_generated as schema
from ai_edge_litert.interpreter import Interpreter, OpResolverType
from ai_edge_litert.tools import flatbuffer_utils

OPSET = 17
# name in the build -> file in the npm package (the detector ships as the packed asset).
SOURCES = {
    "pose_detection": "pose_solution_packed_assets.data",
    "pose_landmark_lite": "pose_landmark_lite.tflite",
    "pose_landmark_full": "pose_landmark_full.tflite",
    "pose_landmark_heavy": "pose_landmark_heavy.tflite",
}
# Outputs kept in the ONNX file: detector boxes+keypoints and score logits; landmark model's 39x5
# landmarks, pose-presence flag, 64x64x39 heatmap (refines the landmarks) and 39x3 world landmarks
# (metres, hip-centred: the pose model's own depth). The segmentation mask is cut off, so
# onnxruntime skips that decoder branch.
DETECTOR_OUTPUTS = ("Identity", "Identity_1")
LANDMARK_OUTPUTS = ("Identity", "Identity_1", "Identity_3", "Identity_4")
HEATMAP_OUTPUT = "Identity_3"
# Largest accepted |ONNX - TFLite| per output (landmarks are in pixels of the 256 px crop, scores
# are logits); the measured figures go into the report.
TOLERANCE = 0.05


def interpreter(path: Path) -> Interpreter:
    return Interpreter(
        model_path=str(path),
        experimental_op_resolver_type=OpResolverType.BUILTIN_WITHOUT_DEFAULT_DELEGATES,
        experimental_preserve_all_tensors=True,
        num_threads=1,
    )


def densify(src: Path, dst: Path) -> int:
    """Write `src` to `dst` with every DENSIFY op replaced by its constant dense output."""
    model = flatbuffer_utils.read_model(str(src))
    densify_codes = {
        i
        for i, code in enumerate(model.operatorCodes)
        if max(code.builtinCode, code.deprecatedBuiltinCode) == schema.BuiltinOperator.DENSIFY
    }
    interp = interpreter(src)
    interp.allocate_tensors()
    inp = interp.get_input_details()[0]
    interp.set_tensor(inp["index"], np.zeros(inp["shape"], dtype=inp["dtype"]))
    interp.invoke()
    if len(model.subgraphs) != 1:
        raise SystemExit(f"{src.name}: expected one subgraph, found {len(model.subgraphs)}")
    graph = model.subgraphs[0]
    kept, replaced = [], 0
    for op in graph.operators:
        if op.opcodeIndex not in densify_codes:
            kept.append(op)
            continue
        out = int(op.outputs[0])
        dense = np.ascontiguousarray(interp.get_tensor(out))
        model.buffers.append(schema.BufferT(data=np.frombuffer(dense.tobytes(), dtype=np.uint8)))
        graph.tensors[out].buffer = len(model.buffers) - 1
        # Empty the now unused sparse input, else the converter tries to read it as dense.
        sparse = graph.tensors[int(op.inputs[0])]
        model.buffers[sparse.buffer].data = None
        sparse.buffer, sparse.sparsity = 0, None
        replaced += 1
    graph.operators = kept
    flatbuffer_utils.write_model(model, str(dst))
    return replaced


def to_onnx(tflite: Path, onnx_path: Path, outputs: tuple[str, ...], provenance: str) -> None:
    """Convert with tf2onnx, byte for byte reproducibly (fixed hash seed, no temp path inside)."""
    cmd = [
        sys.executable,
        "-m",
        "tf2onnx.convert",
        "--tflite",
        str(tflite),
        "--output",
        str(onnx_path),
        "--opset",
        str(OPSET),
        "--outputs",
        ",".join(outputs),
    ]
    # tf2onnx names constants in set-iteration order, which follows the string hash seed.
    env = {**os.environ, "PYTHONHASHSEED": "0"}
    done = subprocess.run(cmd, capture_output=True, text=True, env=env)
    if done.returncode != 0:
        raise SystemExit(f"tf2onnx failed on {tflite.name}:\n{done.stderr[-4000:]}")
    model = onnx.load(str(onnx_path))
    model.graph.doc_string = provenance  # tf2onnx writes the (temporary) input path here
    canonical_constants(model.graph)
    onnx.save(model, str(onnx_path))


def without_output(src: Path, dst: Path, output: str) -> None:
    """The same graph without `output` and the nodes only it needs (same weights, same other outputs)."""
    model = onnx.load(str(src))
    keep = [o.name for o in model.graph.output if o.name != output]
    cut = onnx.utils.Extractor(model).extract_model([i.name for i in model.graph.input], keep)
    cut.graph.doc_string = model.graph.doc_string
    onnx.save(cut, str(dst))


def canonical_constants(graph: onnx.GraphProto) -> None:
    """Name and order the initializers by first use: tf2onnx numbers folded constants in an order
    that changes from run to run, while the node order does not."""
    inits = {t.name: t for t in graph.initializer}
    rename: dict[str, str] = {}
    for node in graph.node:
        for name in node.input:
            if name in inits and name not in rename:
                rename[name] = f"const_{len(rename)}"
    for node in graph.node:
        node.input[:] = [rename.get(name, name) for name in node.input]
    ordered = [inits[old] for old in rename]
    for tensor in ordered:
        tensor.name = rename[tensor.name]
    del graph.initializer[:]
    graph.initializer.extend(ordered)
    del graph.value_info[:]  # optional shape hints, keyed by the old names


def test_inputs(shape: tuple[int, ...], low: float) -> list[np.ndarray]:
    """Seeded inputs in the model's range: noise, and smooth blobs (closer to a photo)."""
    rng = np.random.default_rng(4)
    _, h, w, _ = shape
    yy, xx = np.mgrid[0:h, 0:w] / max(h, w)
    inputs = [rng.uniform(low, 1.0, shape)]
    for _ in range(3):
        img = np.zeros(shape[1:])
        for _ in range(6):
            cx, cy, r = rng.uniform(0.1, 0.9), rng.uniform(0.1, 0.9), rng.uniform(0.05, 0.3)
            img += rng.uniform(0, 1, 3) * np.exp(-((xx - cx) ** 2 + (yy - cy) ** 2) / r**2)[..., None]
        inputs.append((low + (1 - low) * img / img.max())[None])
    return [x.astype(np.float32) for x in inputs]


def compare(tflite: Path, onnx_path: Path) -> dict[str, float]:
    """Max |ONNX - TFLite| per output name over the seeded inputs."""
    interp = interpreter(tflite)
    interp.allocate_tensors()
    inp = interp.get_input_details()[0]
    low = -1.0 if tflite.name.startswith("pose_detection") else 0.0
    opts = ort.SessionOptions()
    opts.intra_op_num_threads = 1
    sess = ort.InferenceSession(str(onnx_path), opts, providers=["CPUExecutionProvider"])
    onnx_in = sess.get_inputs()[0].name
    diffs: dict[str, float] = {}
    for x in test_inputs(tuple(inp["shape"]), low):
        interp.set_tensor(inp["index"], x)
        interp.invoke()
        got = dict(zip([o.name for o in sess.get_outputs()], sess.run(None, {onnx_in: x}), strict=True))
        for det in interp.get_output_details():
            if det["name"] not in got:
                continue
            ref = interp.get_tensor(det["index"])
            d = float(np.max(np.abs(got[det["name"]].reshape(ref.shape) - ref)))
            diffs[det["name"]] = max(diffs.get(det["name"], 0.0), d)
    return diffs


def main(src_dir: Path, out_dir: Path, report_path: Path) -> None:
    package = json.loads((src_dir / "package.json").read_text())
    package = f"{package['name']}@{package['version']}"
    out_dir.mkdir(parents=True, exist_ok=True)
    report: dict[str, dict] = {}
    with tempfile.TemporaryDirectory() as tmp:
        for name, file in SOURCES.items():
            src = src_dir / file
            dense = Path(tmp) / f"{name}.tflite"
            replaced = densify(src, dense)
            provenance = f"converted by taiso from {file} of {package}"
            if name == "pose_detection":
                to_onnx(dense, out_dir / f"{name}.onnx", DETECTOR_OUTPUTS, provenance)
                built = [name]
            else:
                to_onnx(dense, out_dir / f"{name}_heatmap.onnx", LANDMARK_OUTPUTS, provenance)
                without_output(out_dir / f"{name}_heatmap.onnx", out_dir / f"{name}.onnx", HEATMAP_OUTPUT)
                built = [f"{name}_heatmap", name]
            for built_name in built:
                diffs = compare(src, out_dir / f"{built_name}.onnx")  # against the original, sparse file
                report[built_name] = {"source": file, "densified_ops": replaced, "max_abs_diff": diffs}
                worst = max(diffs.values())
                print(f"{built_name}: {replaced} DENSIFY ops baked, max |onnx - tflite| = {worst:.2e}")
                if worst > TOLERANCE:
                    raise SystemExit(f"{built_name}: ONNX differs from TFLite by {diffs} (> {TOLERANCE})")
    report_path.write_text(json.dumps(report, indent=2, sort_keys=True) + "\n")


if __name__ == "__main__":
    if len(sys.argv) != 4:
        raise SystemExit(__doc__)
    main(Path(sys.argv[1]), Path(sys.argv[2]), Path(sys.argv[3]))
