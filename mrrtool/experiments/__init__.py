"""End-to-end experiments: simulation (``mrrtool.sim``) combined with the analyses.

The only layer that imports both the models and the analyses (``docs/design.md``).
"""
