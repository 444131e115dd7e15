"""The bundled robot profiles, ``<name>.yaml`` (installed as the package data ``ik.profiles``; the
repository keeps them in ``data/robots``). :func:`ik.models.bundled_profile` finds them by name."""
