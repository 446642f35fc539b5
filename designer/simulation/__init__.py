"""The closed-loop simulation: one digital or continuous loop, and Monte Carlo campaigns of it."""
