"""Test doubles that speak the real MAVLink wire protocol: a fake autopilot, a lossy proxy."""
