# The two commands of the README's quick start. Each does its own set-up.
.PHONY: render test bench setup

setup:
	@tools/bootstrap

render: setup
	.venv/bin/pipeline render scenes/default.toml -o default.png

test: setup
	.venv/bin/python -m pytest

bench: setup
	.venv/bin/python benchmarks/run.py
