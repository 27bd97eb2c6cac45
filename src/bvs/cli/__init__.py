"""The ``bvs`` command line."""
