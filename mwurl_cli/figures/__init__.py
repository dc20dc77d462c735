"""matplotlib figures drawn from plain data (arrays and labels); one palette keyed by method name."""
