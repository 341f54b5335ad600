"""The ``emmd`` console script: signal handling first (:mod:`emmd_cli.signals`), then the app."""

from emmd_cli import signals

signals.install()

from emmd_cli.cli.app import main  # noqa: E402  (after the handler, so Ctrl-C during imports exits 130)

__all__ = ["main"]
