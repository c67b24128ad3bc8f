"""Hydra's config files: ``python -m ecode.train`` composes ``config.yaml`` with the groups below (a package, so
that Hydra finds them in an installed wheel too)."""
