# episcale: the Makefile only aliases the CLI.
CARGO ?= cargo
BIN = target/debug/episcale
PRESET ?=
JOBS ?=
ARGS = $(if $(PRESET),--preset $(PRESET),) $(if $(JOBS),--jobs $(JOBS),)

.PHONY: bin all fig1 fig2 fig3 fig4 fig5 sweep report dag test test-slurm bench check decide arrest relaxation bracket readme list clean-cache release

release bin:
	$(CARGO) build

all: release
	$(BIN) build all $(ARGS)

fig1 fig2 fig3 fig4 fig5: release
	$(BIN) build $@ $(ARGS)

# Beyond the paper: d* against l_seg over activity x packing (prints its cost first; about
# 1-2 h on 2 cores at the default grid, never part of `all`).
sweep: release
	$(BIN) build sweep-mechanism $(ARGS)

# One HTML page of the reproduction beside the figures, with its screenshot (builds `all`;
# the verdict preset's unless PRESET says otherwise: figures/verdict/report.html).
REPORT_PRESET = $(or $(PRESET),verdict)
report: release
	$(BIN) report --preset $(REPORT_PRESET) $(if $(JOBS),--jobs $(JOBS),)
	bash tools/report-shot.sh $(if $(filter quick,$(REPORT_PRESET)),figures,figures/$(REPORT_PRESET))

check: release
	$(BIN) check $(if $(PRESET),--preset $(PRESET),) $(if $(JOBS),--jobs $(JOBS),)

# The decision campaign of paper.toml's [decide] (Stein's two-stage design): prints its plan,
# then runs stage 1, fixes and runs stage 2, decides; BUDGET is wall time on the local cores.
BUDGET ?= 4h
decide: release
	$(BIN) decide $(ARGS) --budget $(BUDGET)

# Fluid or arrested: MSD, self-overlap and psi_6 of the cached runs of fig4d and fig5a.
arrest: release
	$(BIN) arrest $(if $(PRESET),--preset $(PRESET),)

# The lifetime of the box-scale density modes against L (paper.toml's [relaxation]).
relaxation: release
	$(BIN) relaxation $(ARGS)

# Starts side by side at one box (paper.toml's [bracket]; the long800 preset's numerics).
bracket: release
	$(BIN) bracket --preset $(or $(PRESET),long800) $(if $(JOBS),--jobs $(JOBS),)

# The README's and docs' generated tables, from the committed JSON.
readme: release
	$(BIN) readme

# The stage graph of all targets (text; `episcale dag --format dot` for Graphviz).
dag: release
	$(BIN) dag $(if $(PRESET),--preset $(PRESET),)

list: release
	$(BIN) list $(if $(PRESET),--preset $(PRESET),)

# The default test run: unit + integration tests, insta snapshots (ci preset), minutes.
test:
	$(CARGO) test

# The Slurm executor against a one-node Slurm (root; installs slurm-wlm and munge).
test-slurm:
	bash tools/slurm-localhost.sh start
	$(CARGO) test --test tests slurm -- --ignored --test-threads 1

bench:
	bash tools/bench-doc.sh

clean-cache:
	rm -rf data/cache
