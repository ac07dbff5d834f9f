"""Argument types the subcommands share: what argparse itself would let through but no user means."""

from __future__ import annotations

import argparse


def path(text: str) -> str:
    """A file or folder argument. An empty one is refused: `Path('')` is the current folder, so `--out ''` wrote
    there, `--cache ''` meant no cache and `status ''` complained about '.'."""
    if text == "":
        raise argparse.ArgumentTypeError("empty path (give a file or folder name)")
    return text


def host(text: str) -> str:
    """A listening address. An empty one is refused: it means every interface, which `0.0.0.0` says openly."""
    if not text.strip():
        raise argparse.ArgumentTypeError("empty address (127.0.0.1 for this machine only, 0.0.0.0 for every interface)")
    return text
