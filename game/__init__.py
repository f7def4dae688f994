"""The block-copy game: its rules (pure logic), its renderer and its role."""

import os

os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")  # no banner on every role start
