"""ttpace: time-trial pacing from a course, a rider's power curve and the weather."""

__version__ = "0.1.0"
