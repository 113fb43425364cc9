"""Thin argparse front ends of the ``importance`` subcommands; logic lives elsewhere."""
