"""Hooks on the executor behind Shader.check, .view and .profile: the undefined-behaviour check, line probes, watches."""
