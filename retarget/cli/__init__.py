"""Command line: ``retarget COMMAND ...`` (``retarget --help`` lists them).

Argument parsing (:mod:`retarget.cli.parser`, types in :mod:`retarget.cli.arguments`) and printing
only; the work is done by the library. Every error a user can cause prints one line
(``retarget: error: <file>: <where>: <what>``) and exits with code 2. The entry point is
:func:`retarget.cli.main.main`; this package imports nothing itself, so the later stages' command
modules can use :mod:`retarget.cli.arguments` without importing every command.
"""
