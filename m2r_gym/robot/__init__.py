"""The robot description, no MuJoCo: module parameters, the 12 connection ways, assemblies and their sampling."""
