"""Mesh, moving boundary and time steppers; calls the physics, knows nothing of files."""
