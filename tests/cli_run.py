"""Run the CLI in-process and keep the Python warnings a user would see (shared by the bad-input suites)."""

import warnings

from typer.testing import CliRunner

from emmd_cli.cli.app import app

# Python's default warning filters hide these from users; anything else is printed on stderr.
HIDDEN_BY_DEFAULT = (DeprecationWarning, PendingDeprecationWarning, ImportWarning, ResourceWarning)


def run_recording_warnings(*args, input=None, action: str = "default"):
    """``CliRunner().invoke`` with the warnings shown in ``result.shown_warnings`` (``action``: the filter)."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter(action)
        result = CliRunner().invoke(app, [str(a) for a in args], input=input)
    result.shown_warnings = [f"{w.category.__name__}: {w.message}" for w in caught
                             if not issubclass(w.category, HIDDEN_BY_DEFAULT)]
    return result
