"""Scripted Jacobian-IK controllers: the baseline learned policies are judged against, and their teacher."""

from gantry_env.policies.scripted import ScriptedPickAndPlace, ScriptedPolicy, ScriptedReach, make_scripted_policy

__all__ = ["ScriptedPickAndPlace", "ScriptedPolicy", "ScriptedReach", "make_scripted_policy"]
