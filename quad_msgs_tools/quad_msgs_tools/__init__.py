"""Operator interface, message conversions, bag record/replay/analysis (quad-bag) for the quadrotor graph."""
