# The two commands a newcomer needs: `make study` and `make test`.
CARGO ?= cargo
STUDIES := $(wildcard studies/*.toml)
OUT ?= output

.PHONY: study test bench clean quick models fuzz optimality

study: models
	$(CARGO) run --release --bin stance -- study $(STUDIES) --out $(OUT)
	@bash tools/screenshot-index.sh $(OUT)

# Every study with its [quick] settings (what the test suite runs too).
quick: models
	$(CARGO) run --release --bin stance -- study $(STUDIES) --out $(OUT) --quick
	@bash tools/screenshot-index.sh $(OUT)

test: models
	$(CARGO) fmt --check
	$(CARGO) clippy --all-targets -- -D warnings
	$(CARGO) test --all-targets

bench:
	$(CARGO) bench

# Random mutations of every shipped study file, each run in full (RUN=load: only loaded and
# checked), for MINUTES minutes (STANCE_FUZZ_SEED=N repeats a run); prints the counts the
# README quotes.
MINUTES ?= 10
RUN ?= full
fuzz: models
	STANCE_FUZZ_MINUTES=$(MINUTES) STANCE_FUZZ_RUN=$(RUN) $(CARGO) test --release --test fuzz_studies fuzz_for_minutes -- --ignored --nocapture

# Issue 13's global-optimality check of the robust-pose search against a 100 x 100 grid over
# the pose family at three heights (quick bisection settings; several minutes on 2 cores).
optimality:
	$(CARGO) test --release --test pendulum_variants -- --ignored --nocapture

# Third-party robot descriptions used by the example studies (never committed).
models:
	@bash tools/fetch-models.sh

clean:
	$(CARGO) clean
	rm -rf $(OUT)/*/ $(OUT)/index.html $(OUT)/index.png $(OUT)/figures.png
