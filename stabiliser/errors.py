"""The toolkit's base exception and the option error, in its lowest layer so that every layer can
raise them (:mod:`ik.errors` and :mod:`retarget.errors` add theirs; ``retarget.RetargetError`` is
this class).

Every error a user can cause (a bad file, a bad option, a bad robot profile) is a
:class:`RetargetError` whose message is one line naming the file and the place in it, so the CLI
can print it as it is and exit with code 2.
"""

from __future__ import annotations


class RetargetError(Exception):
    """Base class of every error the toolkit raises on purpose."""


class OptionError(RetargetError):
    """An option has an impossible value (negative fps, unknown solver, ...)."""
