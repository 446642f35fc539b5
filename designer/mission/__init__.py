"""The mission: its file read safely and checked section by section (the model, the readers, the limits)."""
