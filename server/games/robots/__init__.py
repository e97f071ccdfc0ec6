"""Boccia hardware (thesis §5.2): IR camera, ball tracking, fuzzy heading control, Sphero driver."""
