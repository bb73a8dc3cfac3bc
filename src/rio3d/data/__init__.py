"""Package data: the label table and the shipped network weights (not Python code)."""
