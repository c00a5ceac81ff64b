"""prtkit: Precomputed Radiance Transfer toolkit.

The package follows the PRT chain: :mod:`prtkit.sh` (basis), :mod:`prtkit.fitting`
(least squares and orthogonal projection), :mod:`prtkit.lights`,
:mod:`prtkit.geometry` (meshes and ray casting), :mod:`prtkit.transfer` (baking),
:mod:`prtkit.runtimes.gl`, :mod:`prtkit.compress`, :mod:`prtkit.io` and the :mod:`prtkit.cli`.
"""

__version__ = "0.1.0"
