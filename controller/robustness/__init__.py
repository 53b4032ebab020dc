"""The robustness study (docs/robustness.md): the uncertainty box and its samples (``box``),
the study's analysis (``analysis``)."""
