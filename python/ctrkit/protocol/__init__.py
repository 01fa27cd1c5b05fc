"""Wire protocols: the network master's packets (teleop.py, docs/teleop-protocol.md)."""
