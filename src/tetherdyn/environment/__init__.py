"""Orbit and environment models: the reference orbit and what the surroundings put on a node.

Standalone, SI physics (numpy/scipy; numba only for the compiled table lookups the kernels
will call).  Nothing here imports xarray, matplotlib, typer or the configuration layer, and the
heavy reference libraries (``pymsis`` for NRLMSIS, ``ppigrf`` for IGRF) are imported only
inside the functions that call them.

Modules
-------
constants
    Earth constants (WGS84 / EGM2008) with their sources.
earth
    Time (epoch, GMST), ECI <-> ECEF rotation and WGS84 geodetic coordinates.
orbit
    The reference orbit of the centre of mass: Kepler (analytic) and J2 (numerical), the
    orbital (Hill) frame, its angular velocity and acceleration, the gravity-gradient tensor.
atmosphere
    Exponential and NRLMSIS density, compiled density lookup, co-rotating wind, drag forces.
magnetic
    Dipole and IGRF field, compiled field lookup, Lorentz force on a current-carrying segment.
tables
    The compiled (numba) interpolation on uniform grids shared by the density and field tables.

See docs/environment.md for the equations, sources, defaults and what is neglected.
"""
