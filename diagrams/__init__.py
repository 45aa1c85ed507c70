"""Diagrams: assemble the systems of drake_systems into closed loops, with named ports."""
