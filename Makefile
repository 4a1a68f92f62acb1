# The two commands a newcomer needs: `make study` and `make test`.
CARGO ?= cargo
STUDIES := $(wildcard studies/*.toml)
OUT ?= output

.PHONY: study test bench clean quick models

study: models
	$(CARGO) run --release --bin stance -- study $(STUDIES) --out $(OUT)

# Every study with its [quick] settings (what the test suite runs too).
quick: models
	$(CARGO) run --release --bin stance -- study $(STUDIES) --out $(OUT) --quick

test: models
	$(CARGO) fmt --check
	$(CARGO) clippy --all-targets -- -D warnings
	$(CARGO) test --all-targets

bench:
	$(CARGO) bench

# Third-party robot descriptions used by the example studies (never committed).
models:
	@bash tools/fetch-models.sh

clean:
	$(CARGO) clean
	rm -rf $(OUT)/*/ $(OUT)/index.html
