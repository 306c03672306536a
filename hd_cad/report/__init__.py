"""What a person reads: the plots of the conjugate profile, the optimisation and the
sensitivity study, and the run's report.md."""
