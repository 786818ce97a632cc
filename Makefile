# Two commands do all the set-up: `make demo` (the main job) and `make test`.
# Each creates .venv from requirements.txt when it is missing or out of date.
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed

.PHONY: demo test lint bench clean

# --use-pep517: the console scripts go beside the venv's python (.venv/bin). With `wheel` installed,
# pip would otherwise run the legacy `setup.py develop`, which puts them in setup.cfg's ament script_dir.
$(STAMP): requirements.txt setup.py setup.cfg package.xml
	@test -x $(PY) || python3 -m venv $(VENV)
	@echo "installing requirements.txt into $(VENV) (log: $(VENV)/pip.log)"
	@$(PY) -m pip install --disable-pip-version-check -r requirements.txt > $(VENV)/pip.log 2>&1 \
		|| { tail -n 40 $(VENV)/pip.log; exit 1; }
	@$(PY) -m pip install --disable-pip-version-check --no-deps --use-pep517 -e . >> $(VENV)/pip.log 2>&1 \
		|| { tail -n 40 $(VENV)/pip.log; exit 1; }
	@touch $(STAMP)

# One folder per demo run (:= so the date is taken once, not at every use).
ifndef RUN_DIR
RUN_DIR := runs/$(shell date +%Y%m%d-%H%M%S)
endif

demo: $(STAMP)
	$(VENV)/bin/ftc_arm run --config config/paper.yaml --controller ftc --out $(RUN_DIR)/ftc
	$(VENV)/bin/ftc_arm run --config config/paper.yaml --controller ctc --out $(RUN_DIR)/ctc
	@echo "both runs from their bags (Figs. 3-5 of FTC against no FTC, metrics.json):"
	$(VENV)/bin/ftc_arm metrics $(RUN_DIR)/ftc/bag $(RUN_DIR)/ctc/bag --plots $(RUN_DIR)
	@echo "offline core for comparison:"
	$(VENV)/bin/ftc_arm sim --config config/paper.yaml --controller ftc ctc
	@echo "everything is in $(RUN_DIR)"

lint: $(STAMP)
	$(VENV)/bin/ruff check ftc_arm_ros test tools setup.py examples
	$(VENV)/bin/mypy

test: lint
	$(VENV)/bin/python -m pytest

bench: $(STAMP)
	$(VENV)/bin/ftc_arm bench --offline

clean:
	rm -rf $(VENV) build install log .mypy_cache .pytest_cache .ruff_cache *.egg-info
