// Builds the page into dist/: the bundled script, the HTML and styles, and the files of MediaPipe's
// web pose solution (from the npm package) that the on-phone mode loads. The server serves dist/
// at /capture and /capture/app/ (server/web/capture.py); nothing is fetched from the internet.
import { build } from "esbuild";
import { copyFileSync, mkdirSync, rmSync } from "node:fs";

const MEDIAPIPE = "node_modules/@mediapipe/pose";
const MEDIAPIPE_FILES = [
  "pose.js",
  "pose_solution_packed_assets.data",
  "pose_solution_packed_assets_loader.js",
  "pose_solution_simd_wasm_bin.data",
  "pose_solution_simd_wasm_bin.js",
  "pose_solution_simd_wasm_bin.wasm",
  "pose_solution_wasm_bin.js",
  "pose_solution_wasm_bin.wasm",
  "pose_web.binarypb",
  "pose_landmark_lite.tflite",
  "pose_landmark_full.tflite",
];

rmSync("dist", { recursive: true, force: true });
mkdirSync("dist/mediapipe", { recursive: true });
await build({
  entryPoints: ["src/main.js"],
  bundle: true,
  format: "esm",
  target: ["chrome90", "safari15", "firefox100"],
  minify: true,
  sourcemap: true,
  outfile: "dist/main.js",
  loader: { ".json": "json" },
  logLevel: "warning",
});
copyFileSync("src/index.html", "dist/index.html");
copyFileSync("src/style.css", "dist/style.css");
for (const name of MEDIAPIPE_FILES) copyFileSync(`${MEDIAPIPE}/${name}`, `dist/mediapipe/${name}`);
console.log("phone capture page built into dist/");
