"""Nonlinear quadrotor plant: Newton-Euler rigid body, blade-element/momentum rotors, DC motors; plant_sim node."""
