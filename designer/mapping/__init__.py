"""The map of the field: Gaussian processes (exact and sparse), the noisy-input GP, and map studies."""
