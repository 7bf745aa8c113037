"""What a robot would check: the independent check of a path and the metrics of driving it."""
