// ESLint for the browser code: the phone page, its build script and node tests, and the
// dashboard's live view. `npm run lint` (run by scripts/test) lints from the repository root, so
// that server/dashboard/static is inside the base path; patterns hold from either directory.
import js from "@eslint/js";
import globals from "globals";

export default [
  { ignores: ["**/dist/", "**/node_modules/"] },
  js.configs.recommended,
  { languageOptions: { globals: globals.browser } },
  {
    files: ["**/build.mjs", "**/eslint.config.js", "**/test/**/*.mjs"],
    languageOptions: { globals: globals.node },
  },
  {
    rules: {
      "no-unused-vars": ["error", { argsIgnorePattern: "^_", caughtErrors: "none" }],
      eqeqeq: "error",
      "prefer-const": "error",
      "no-var": "error",
    },
  },
];
