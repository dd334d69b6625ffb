"""Tools that use more than one back end: the command line, the benchmark, the blend grid, course handouts.

This package sits on top of ``softrender``, ``glref`` and ``viewer``; none of them imports it.
"""
