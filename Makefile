# The two commands of the README's quick start (render, test); each does its own set-up.
.PHONY: render test bench gallery docs setup

setup:
	@tools/bootstrap

render: setup
	.venv/bin/pipeline render scenes/default.toml -o default.png

test: setup
	.venv/bin/python -m pytest -n auto

bench: setup
	.venv/bin/python benchmarks/run.py

gallery: setup
	.venv/bin/python tools/gallery

docs: setup
	.venv/bin/python -m sphinx -q -W --keep-going -b html docs/api docs/api/_build/html
	@echo "API reference: docs/api/_build/html/index.html"
