"""What a run writes and says, and where its ranks meet: under ``mpiexec`` every rank makes the same
engine calls, but only rank 0 writes files or prints (the engine reads data and restart files on
rank 0 only)."""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from cdem.io import finite, overwrite_in_place, write_json, write_text
from cdem.running.engine import mpi_barrier


@dataclass
class RankIO:
    out: Path  # the run folder (absolute)
    rank: int = 0
    nprocs: int = 1
    echo: Callable[[str], Any] | None = print

    def write(self, rel: str, text: str) -> None:
        """Write ``text`` to ``out/rel`` atomically (rank 0)."""
        if self.rank == 0:
            write_text(self.out / rel, text)

    def json(self, rel: str, data: Any) -> None:
        """Write ``data`` as JSON to ``out/rel`` atomically (rank 0)."""
        if self.rank == 0:
            write_json(self.out / rel, data)

    def json_in_place(self, rel: str, data: Any) -> bool:
        """Rewrite the existing ``out/rel`` in place (rank 0), for a disk too full for the atomic writer;
        True when it was written (on the other ranks: nothing to write)."""
        if self.rank != 0:
            return True
        return overwrite_in_place(self.out / rel, (json.dumps(finite(data), indent=2, allow_nan=False) + "\n").encode())

    def say(self, msg: str) -> None:
        if self.rank == 0 and self.echo:
            self.echo(msg)

    def barrier(self) -> None:
        """Every rank waits here for rank 0's files: under mpiexec a rank that left first could let the
        launcher end the job before rank 0 had written (seen as exit code 0 without a summary)."""
        if self.nprocs > 1:
            mpi_barrier()
