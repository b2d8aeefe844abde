"""shearnet: LF-DEM simulation of dense shear-thickening suspensions and k-core analysis
of their frictional contact network."""
__version__ = "0.1.0"
