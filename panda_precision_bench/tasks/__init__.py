"""The manipulation tasks. Each task knows its scene, its goal sampling and its success test."""

from panda_precision_bench.tasks.base import Task
from panda_precision_bench.tasks.flip import FlipTask
from panda_precision_bench.tasks.pick_and_place import PickAndPlaceTask
from panda_precision_bench.tasks.pick_and_place_rotate import PickAndPlaceRotateTask
from panda_precision_bench.tasks.push import PushTask
from panda_precision_bench.tasks.push_and_balance import PushAndBalanceTask
from panda_precision_bench.tasks.push_and_rotate import PushAndRotateTask
from panda_precision_bench.tasks.reach import ReachTask
from panda_precision_bench.tasks.slide import SlideTask
from panda_precision_bench.tasks.stack import StackTask

__all__ = [
    "FlipTask",
    "PickAndPlaceRotateTask",
    "PickAndPlaceTask",
    "PushAndBalanceTask",
    "PushAndRotateTask",
    "PushTask",
    "ReachTask",
    "SlideTask",
    "StackTask",
    "Task",
]
