"""The depth-camera path of thesis §3.2 (SPEC §8): depth frames, their sources and recordings, a
capsule-body renderer for ground truth, foreground extraction, GNG-U and the PSO skeleton fit."""
