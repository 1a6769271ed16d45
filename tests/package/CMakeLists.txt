# Packaging tests (filled in with the solver).
