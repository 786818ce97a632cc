"""Seeded Gaussian noise: the one rule by which every run draws its random numbers.

A run's sensor noise and its disturbance noise each come from their own generator,
``numpy.random.default_rng(seed)``: one vector of ``width`` standard normals per step, in step
order, times the standard deviations. A plant node draws a step at a time, the batch engine a
block of steps for many runs at once; numpy's Generator gives the same numbers for one draw of
shape (m, width) as for m draws of ``width`` (test/test_noise.py checks it), so both see the
same floats.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from .types import FloatArray

NOISE_LANE_STEPS = 1 << 18
"""Runs x steps of noise drawn at once (2 MB per number drawn per step)."""


class NoiseStream:
    """Standard normals of several runs' generators, ``width`` per step, in order, drawn a block at a time.

    ``steps`` bounds the block: a stream that is asked one step at a time (a plant node) gives 1,
    so its generator is never ahead of the steps taken and its state is a resume point.
    """

    def __init__(self, seeds: Sequence[int], width: int, scale: FloatArray, steps: int) -> None:
        self.generators = [np.random.default_rng(seed) for seed in seeds]
        self.width = width
        self.scale = scale
        """(G, width): each stream's standard deviations."""
        self.block = max(1, min(steps, NOISE_LANE_STEPS // max(1, len(seeds))))
        self._buffer = np.empty((len(seeds), self.block, width))  # generator, step, number
        self._at = self.block  # used up: the first take draws

    def draws(self, steps: int) -> FloatArray:
        """The next ``steps`` standard normals of every stream, shape (steps, G, width).

        May be a view of the stream's buffer: valid until the next call.
        """
        parts: list[FloatArray] = []
        while steps > 0:
            if self._at == self.block:  # draw the next block of every stream in place
                parts = [p.copy() for p in parts]  # views of the buffer about to be overwritten
                for i, rng in enumerate(self.generators):
                    rng.standard_normal((self.block, self.width), out=self._buffer[i])
                self._at = 0
            m = min(steps, self.block - self._at)
            parts.append(self._buffer[:, self._at:self._at + m].transpose(1, 0, 2))
            self._at += m
            steps -= m
        return parts[0] if len(parts) == 1 else np.concatenate(parts)

    def take(self, steps: int) -> FloatArray:
        """The next ``steps`` draws times the scale, shape (steps, G, width)."""
        return self.scale * self.draws(steps)

    @property
    def state(self) -> dict[str, object]:
        """The one generator's position (JSON-able): a resume point when nothing is drawn ahead."""
        if len(self.generators) != 1 or self._at != self.block:
            raise ValueError("NoiseStream.state: only a single stream with nothing drawn ahead has a resume point")
        return dict(self.generators[0].bit_generator.state)

    @state.setter
    def state(self, value: dict[str, object]) -> None:
        if len(self.generators) != 1:
            raise ValueError("NoiseStream.state: only a single stream can be resumed")
        self.generators[0].bit_generator.state = dict(value)
        self._at = self.block
