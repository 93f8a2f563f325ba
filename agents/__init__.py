"""Expert policies over the regrasp environments and the learned arm-count predictor.

The planners become expert policies here in a later release; the package is importable now
so that the distribution's layout is stable.
"""

__version__ = "0.1.0"
