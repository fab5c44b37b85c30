"""The multibody car: MJCF rendering, suspension modules, linkage analysis, build, modes."""
