"""What every role shares: messages, keys, bus, config and clock."""

__version__ = "0.1.0"
