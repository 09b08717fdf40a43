"""Test doubles that speak the real MAVLink wire protocol: a fake autopilot and a lossy link proxy."""
