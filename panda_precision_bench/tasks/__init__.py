"""The manipulation tasks. Each task knows its scene, its goal sampling and its success test."""

from panda_precision_bench.tasks.base import Task
from panda_precision_bench.tasks.push import PushTask
from panda_precision_bench.tasks.reach import ReachTask

__all__ = ["PushTask", "ReachTask", "Task"]
