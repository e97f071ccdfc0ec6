// Where the player is asked to move (`npm test`): a back to the phone, which the server reads after
// repairing the pose model's front/back flips, is told whether the phone or the server found the
// keypoints, and has a sentence in every catalogue.
import assert from "node:assert/strict";
import { readFileSync } from "node:fs";
import { test } from "node:test";

import { adviceFromFeedback, faceThePhone } from "../src/placement.js";

const AWAY = { status: "tracking", problem: "facing_away" };

test("a back to the phone asks the player to face it", () => {
  assert.equal(adviceFromFeedback(AWAY), "face_the_phone");
  assert.equal(adviceFromFeedback({ status: "tracking", problem: null }), "good");
});

test("the phone's own keypoints defer to the server on facing", () => {
  assert.equal(faceThePhone("good", AWAY), "face_the_phone");
  assert.equal(faceThePhone("step_back", AWAY), "step_back"); // moving comes first
  assert.equal(faceThePhone("good", { status: "tracking" }), "good");
  assert.equal(faceThePhone("good", null), "good");
});

test("every catalogue has the sentence", () => {
  for (const lang of ["en", "ja"]) {
    const catalogue = JSON.parse(readFileSync(new URL(`../src/locales/${lang}.json`, import.meta.url)));
    assert.ok(catalogue.placement.face_the_phone, lang);
  }
});
