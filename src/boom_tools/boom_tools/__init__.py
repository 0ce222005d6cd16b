"""boom_tools: recording, replay, analysis reports and the live rerun view of the boom graph.

Algorithms and file handling (bag reading and writing, indices, plots, the rerun adapter) are
plain Python; only the ``*_node.py`` and ``ros_*.py`` modules import rclpy.
"""
