"""Pose estimation library: numpy in, numpy out; no web, no database.

Stages: keypoints (2D input, masking) -> calibration (limb lengths from a T-pose) ->
kinematics (Denavit-Hartenberg arm model) + projection -> optimisers (SSGA, DTW-SSGA, PSO)
-> dtw / templates (exercise scoring, pose classification). `pipeline` ties them together
per person; `synthetic` renders ground-truth trajectories for tests and benchmarks.
"""
