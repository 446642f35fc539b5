"""What is proven of a design: the checks of its table and runs, the certified bound, falsification."""
