"""Importers of other pose tools' output into Taiso keypoint streams."""
