# The two commands of the README's quick start (render, test); each does its own set-up.
.PHONY: render test bench fuzz mutate gallery docs setup

setup:
	@tools/bootstrap

render: setup
	.venv/bin/pipeline render scenes/default.toml -o default.png

test: setup
	.venv/bin/python -m pytest -n auto

# The peers (DEODR, pixerise) come with the bench extra, installed once.
bench: setup
	@[ .venv/.bench-installed -nt pyproject.toml ] || { .venv/bin/python -m pip install -q -e '.[bench]' && touch .venv/.bench-installed; }
	.venv/bin/python benchmarks/run.py

# Thousands of hostile draws and scene files (tests/gl/test_fuzz.py, tests/scene/test_scene_fuzz.py) and of random draws on
# both engines (tests/gl/test_compiled_front_end.py); the test suite runs a short slice of the same.
fuzz: setup
	PIPELINE_FUZZ_EXAMPLES=10000 .venv/bin/python -m pytest -n auto -p no:cacheprovider tests/gl/test_fuzz.py tests/scene/test_scene_fuzz.py \
		tests/gl/test_compiled_front_end.py

# Mutation testing, an area at a time against its tests (tools/mutate; areas in pyproject.toml):
# make mutate [AREAS="textures scene"] [MODULES=pipeline/textures/wrap.py] [SAMPLE=40] [JOBS=1]
mutate: setup
	.venv/bin/python tools/mutate $(AREAS) $(if $(MODULES),--modules "$(MODULES)") $(if $(SAMPLE),--sample $(SAMPLE)) \
		$(if $(JOBS),--jobs $(JOBS))

gallery: setup
	.venv/bin/python tools/gallery

docs: setup
	.venv/bin/python -m sphinx -q -W --keep-going -b html docs/api docs/api/_build/html
	@echo "API reference: docs/api/_build/html/index.html"
