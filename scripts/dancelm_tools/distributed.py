"""Several training processes (torchrun) that train like one.

A run under `torchrun --nproc_per_node N scripts/train.py ...` must follow the same
trajectory as the one-process run, so a result does not depend on how many processes made
it and a checkpoint resumes under any number of them:

- every process draws the whole global batch from the same seeded sampler and keeps its own
  rows (`World.shard`): the N processes together train on exactly the windows one process
  would draw, and the sampler's state is the same everywhere (drawing a window is cheap
  next to a training step on it);
- the loss is a sum over frames divided by the frame count of the whole global batch
  (`World.sum` of the counts), times N because DistributedDataParallel averages the
  gradients of the N processes: the gradient is the one-process gradient;
- rank 0's clock is the run's clock (`World.from_main`), so the schedules and the
  time-budget stop agree on every process;
- rank 0 reads the checkpoint and hands it to the others (`World.object_from_main`), and
  only rank 0 writes.

Without torchrun (WORLD_SIZE unset or 1) `World()` is the one process and every method is
the identity.
"""

from __future__ import annotations

import os

import torch


class World:
    """This process's place among the training processes: rank, size, collectives."""

    def __init__(self, rank: int = 0, size: int = 1, device: torch.device | None = None):
        self.rank, self.size = rank, size
        self.device = device or torch.device("cpu")  # where the collectives' tensors live

    @classmethod
    def start(cls, device: torch.device) -> World:
        """The world torchrun describes in the environment (one process without it)."""
        if int(os.environ.get("WORLD_SIZE", "1")) <= 1:
            return cls(device=device)
        import torch.distributed as dist

        dist.init_process_group("nccl" if device.type == "cuda" else "gloo")
        return cls(dist.get_rank(), dist.get_world_size(), device)

    @property
    def distributed(self) -> bool:
        return self.size > 1

    @property
    def main(self) -> bool:
        return self.rank == 0

    def rows(self, batch: int) -> slice:
        """This process's rows of a global batch (the first batch % size processes one
        more), refused when some process would get none."""
        if batch < self.size:
            raise ValueError(
                f"--batch {batch} is the global batch, shared by {self.size} processes: "
                f"it must be at least {self.size}"
            )
        return slice(self.rank * batch // self.size, (self.rank + 1) * batch // self.size)

    def shard(self, tensors):
        """This process's rows of each tensor of a global batch."""
        if not self.distributed:
            return list(tensors)
        part = self.rows(len(tensors[0]))
        return [t[part] for t in tensors]

    def sum(self, values: torch.Tensor) -> torch.Tensor:
        """The element-wise sum of `values` over the processes (float64, on every process)."""
        out = values.detach().to(self.device, torch.float64)
        if self.distributed:
            import torch.distributed as dist

            dist.all_reduce(out, op=dist.ReduceOp.SUM)
        return out

    def from_main(self, value: float) -> float:
        """Rank 0's value of a number, on every process."""
        if not self.distributed:
            return value
        import torch.distributed as dist

        t = torch.tensor([value], dtype=torch.float64, device=self.device)
        dist.broadcast(t, src=0)
        return float(t.item())

    def object_from_main(self, obj):
        """Rank 0's object (any picklable value, e.g. a checkpoint), on every process."""
        if not self.distributed:
            return obj
        import torch.distributed as dist

        box = [obj if self.main else None]
        dist.broadcast_object_list(box, src=0, device=self.device)
        return box[0]

    def close(self) -> None:
        if self.distributed:
            import torch.distributed as dist

            dist.destroy_process_group()
