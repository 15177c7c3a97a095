"""Experiments on the graph: node processes, scenario runner, comparison and report, the demo."""
