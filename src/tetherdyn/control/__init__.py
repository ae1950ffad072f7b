"""Reel control laws behind one small protocol (see :mod:`tetherdyn.control.laws`)."""
