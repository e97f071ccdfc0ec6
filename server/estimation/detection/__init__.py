"""Parts of the 2D detector (server.estimation.detector): frame validation and BlazePose math."""
