"""Edges: files, plots and (later) Zenoh, MCAP and Rerun. The physics never imports this."""
