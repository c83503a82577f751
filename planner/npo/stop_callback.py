"""IPOPT's iteration callback that stops a solve at the request's deadline."""

from __future__ import annotations

from typing import Any

import casadi as ca

from rksp.planner.core.deadline import Deadline


class DeadlineCallback(ca.Callback):
    """IPOPT iteration callback: requests a stop once the armed deadline has passed."""

    def __init__(self, nx: int, ng: int, np_: int) -> None:
        ca.Callback.__init__(self)
        self.nx, self.ng, self.np_ = nx, ng, np_
        self.deadline = Deadline.never()
        self.stopped = False
        self.construct("deadline", {})

    def arm(self, deadline: Deadline) -> None:
        """Watch ``deadline`` during the next solve."""
        self.deadline, self.stopped = deadline, False

    def get_n_in(self) -> int:
        return ca.nlpsol_n_out()

    def get_n_out(self) -> int:
        return 1

    def get_name_in(self, i: int) -> str:
        return str(ca.nlpsol_out(i))

    def get_name_out(self, i: int) -> str:
        return "ret"

    def get_sparsity_in(self, i: int) -> ca.Sparsity:
        name = ca.nlpsol_out(i)
        sizes = {"f": 1, "x": self.nx, "lam_x": self.nx, "g": self.ng, "lam_g": self.ng,
                 "p": self.np_, "lam_p": self.np_}
        return ca.Sparsity.dense(sizes.get(name, 0), 1)

    def eval(self, arg: list[Any]) -> list[int]:
        self.stopped = self.stopped or self.deadline.expired()
        return [1 if self.stopped else 0]
