"""The model: the DCA tooth, the wave generator, the kinematics, the conjugate rigid-gear
profile (envelope theory) and the metrics and objective of the dual-conjugate zone."""
