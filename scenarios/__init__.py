"""Scenario scripts: parse arguments, build a closed loop, run it, write results.

Each scenario module has `main(argv)`; `sam-damping simulate NAME ...` runs it.
"""
