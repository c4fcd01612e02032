"""concrete-dem: a discrete-element laboratory for concrete (command ``cdem``)."""

__version__ = "0.1.0"
