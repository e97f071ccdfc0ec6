"""MediaPipe's own Python pipeline on a video -> COCO-17 keypoints per frame (.npy), for
bench/detector_real.py. Runs with the Python of a throwaway venv that has `mediapipe==0.10.14`
(the last release whose wheel ships pose_detection.tflite and pose_landmark_full.tflite, so
nothing downloads; model_complexity=1 is the full model), never with the server's.

Usage: MEDIAPIPE_PYTHON bench/mediapipe_dump.py VIDEO OUT.npy
Writes (frames, 17, 3) [x, y, visibility] in pixels, NaN where it found nobody (one person at most:
the legacy Pose solution tracks a single person).
"""

import sys

import cv2
import mediapipe as mp
import numpy as np

COCO_FROM_BLAZEPOSE = [0, 2, 5, 7, 8, 11, 12, 13, 14, 15, 16, 23, 24, 25, 26, 27, 28]


def main(video: str, out: str) -> None:
    cap = cv2.VideoCapture(video)
    frames = []
    with mp.solutions.pose.Pose(model_complexity=1, static_image_mode=False) as pose:
        while True:
            ok, frame = cap.read()
            if not ok:
                break
            h, w = frame.shape[:2]
            res = pose.process(cv2.cvtColor(frame, cv2.COLOR_BGR2RGB))
            kp = np.full((17, 3), np.nan)
            if res.pose_landmarks:
                lms = res.pose_landmarks.landmark
                kp = np.array([[lms[i].x * w, lms[i].y * h, lms[i].visibility] for i in COCO_FROM_BLAZEPOSE])
            frames.append(kp)
    np.save(out, np.array(frames))


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2])
