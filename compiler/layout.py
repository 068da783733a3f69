"""Where each named piece of the decision vector lives.

Flattening order, written once: a block of shape ``shape`` occupies
``x[start : start + prod(shape)]`` in C order (last axis fastest).  A surface
field of degrees (m, n) has shape ``(m+1, n+1, 3)``: control point ``[i, j]``
component ``k`` sits at ``start + (i (n+1) + j) 3 + k``.
"""

from __future__ import annotations

from dataclasses import dataclass
from math import prod

import casadi as ca
import numpy as np


@dataclass(frozen=True)
class Block:
    """One named slice of the decision vector."""

    name: str
    start: int
    shape: tuple[int, ...]

    @property
    def size(self) -> int:
        return prod(self.shape)

    @property
    def slice(self) -> slice:
        return slice(self.start, self.start + self.size)


@dataclass(frozen=True)
class Layout:
    """The decision vector as named blocks, in order."""

    blocks: tuple[Block, ...]

    @classmethod
    def of(cls, shapes: dict[str, tuple[int, ...]]) -> Layout:
        """Blocks laid end to end in the order of ``shapes``."""
        blocks, start = [], 0
        for name, shape in shapes.items():
            blocks.append(Block(name, start, tuple(shape)))
            start += prod(shape)
        return cls(tuple(blocks))

    @property
    def size(self) -> int:
        return sum(block.size for block in self.blocks)

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(block.name for block in self.blocks)

    def __contains__(self, name: str) -> bool:
        return name in self.names

    def block(self, name: str) -> Block:
        for block in self.blocks:
            if block.name == name:
                return block
        raise KeyError(f"no block {name!r} in the layout (blocks: {', '.join(self.names)})")

    def unpack(self, x: np.ndarray) -> dict[str, np.ndarray]:
        """Named arrays (copies) from a numeric decision vector."""
        x = np.asarray(x, dtype=float).reshape(-1)
        if x.size != self.size:
            raise ValueError(f"expected a vector of {self.size} numbers, got {x.size}")
        return {b.name: x[b.slice].reshape(b.shape).copy() for b in self.blocks}

    def pack(self, values: dict[str, np.ndarray]) -> np.ndarray:
        """The decision vector from named arrays (every block must be given)."""
        x = np.empty(self.size)
        for block in self.blocks:
            x[block.slice] = np.broadcast_to(np.asarray(values[block.name], dtype=float),
                                             block.shape).reshape(-1)
        return x

    def components(self, x: ca.SX | ca.MX, name: str) -> list[ca.SX | ca.MX]:
        """A surface block ``(m+1, n+1, k)`` of a symbolic ``x`` as ``k`` matrices."""
        block = self.block(name)
        rows, cols, count = block.shape
        index = np.arange(block.size).reshape(block.shape) + block.start
        # CasADi reshapes column-major: gather the entries column by column
        return [ca.reshape(x[index[:, :, k].T.reshape(-1).tolist()], rows, cols)
                for k in range(count)]

    def entries(self, x: ca.SX | ca.MX, name: str) -> ca.SX | ca.MX:
        """A block of a symbolic ``x`` as a matrix ``(rows, cols)`` (C order)."""
        block = self.block(name)
        rows = block.shape[0] if block.shape else 1
        cols = block.size // rows if rows else 0
        index = np.arange(block.size).reshape(rows, cols) + block.start
        return ca.reshape(x[index.T.reshape(-1).tolist()], rows, cols)
