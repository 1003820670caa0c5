"""Scripted Jacobian-IK controllers: the baseline learned policies are judged against, and their teacher.

The shared part is :class:`ScriptedPolicy`; each task's controller lives beside its task, in the task's
file (``from gantry_env.envs.tasks.reach import ScriptedReach``), named by the task's ``scripted_policy``,
and :func:`make_scripted_policy` builds the one of an env's task.
"""

from __future__ import annotations

from gantry_env.policies.scripted import ScriptedPolicy, make_scripted_policy

__all__ = ["ScriptedPolicy", "make_scripted_policy"]
