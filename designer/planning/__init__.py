"""The planning stage: the phase table, the dwell bounds, the heuristic and the optimised (NLP) design, the reference trajectory."""
