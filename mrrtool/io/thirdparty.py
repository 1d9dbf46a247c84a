"""Our terms with the third-party readers (mcap, rosbags, the decompressors under them): the
batch size where they hand messages over one by one, and what they raise on a damaged file.

A leaf: it imports nothing from ``mrrtool.io``, so every reader module can use it.
"""

from __future__ import annotations

import struct

import zstandard
from mcap.exceptions import McapError

BATCH = 65536  # messages per batch where a library hands messages over one by one
# what decompressing a damaged chunk raises: zstandard, lz4 (RuntimeError), bz2 (OSError, ValueError)
DECOMPRESS_ERRORS: tuple[type[BaseException], ...] = (zstandard.ZstdError, RuntimeError, OSError, ValueError, EOFError)
# what the mcap package raises on a damaged file (KeyError: mcap 1.6 on a summary that indexes
# channels it does not repeat; OverflowError, MemoryError: a corrupt record length it allocates;
# it decompresses chunks with zstandard and lz4)
MCAP_ERRORS: tuple[type[BaseException], ...] = (
    McapError, struct.error, KeyError, IndexError, OverflowError, MemoryError, *DECOMPRESS_ERRORS)
