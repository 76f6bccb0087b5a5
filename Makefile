# The walkthrough compiler: one target per intermediate file.
#
#   make sample                     build the three-room sample through every stage
#   make test                       run the test suite
#   make samples/office/office.poly build exactly what that file needs
#   make path/to/MODEL.walk         a model's whole walkthrough (make help lists every per-file target)
#   make help                       list the targets
#
# Any model works the same way: put MODEL.dxf in a folder (with an optional
# MODEL.scmap surface map and MODEL.lum luminaire schedule beside it) and ask
# for MODEL.poly, MODEL.sc, MODEL.circuit or MODEL.template.

SHELL := bash
.SHELLFLAGS := -eu -o pipefail -c
.DELETE_ON_ERROR:
.SUFFIXES:
MAKEFLAGS += --no-builtin-rules --warn-undefined-variables
.SECONDEXPANSION:
.DEFAULT_GOAL := help

PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
SAMPLE ?= threeroom
SAMPLES := threeroom office hall
EXPORT_SAMPLES := eplus espr
# Building information models the project writes itself (samples/ifc/generate.py)
IFC_SAMPLES := ifc2x3 ifc4
MODELS_DIR ?= ../shared/models
# Extra options for a stage, e.g. make DXF2POLY_FLAGS='--units in' x.poly
DXF2POLY_FLAGS ?=
DXF2SC_FLAGS ?=
DXF2CIRCUIT_FLAGS ?=
DXF2TEMPLATE_FLAGS ?=
PLAN2DXF_FLAGS ?=
IFC2DXF_FLAGS ?=
PARTITION_FLAGS ?=
# Per-model partition options, added to PARTITION_FLAGS. The office's walls
# are hollow with window reveals through them: at the default threshold
# (0.55) a reveal's jamb planes (occlusion 0.5) do not split the cell that
# holds both the wall's hollow and the window, and the conservative PVS of
# every hollow then reaches the rooms through it (minimum speedup 2.2);
# at 0.5 the window is a cell of its own (minimum 3.6, 875 cells). The hall
# is one open room: at 0.5 its pew rows cut it into 424 cells and the
# conservative search takes minutes for no smaller PVS.
PARTITION_FLAGS.office := --threshold 0.5
model_name = $(patsubst %.repaired,%,$(notdir $(1)))
partition_flags = $(PARTITION_FLAGS) $(if $(filter undefined,$(origin PARTITION_FLAGS.$(call model_name,$(1)))),,$(PARTITION_FLAGS.$(call model_name,$(1))))
OPENINGS_FLAGS ?=
DEDUPE_FLAGS ?=
RETESS_FLAGS ?=
RADIOSITY_FLAGS ?=
CELLS_FLAGS ?=
# Processes that share one cells run or one radiosity run's dicing (the output is the same bytes)
JOBS ?= $(shell nproc 2>/dev/null || echo 1)
# The DXF front end's parse cache (walklib/dxf/cache.py): dxf2poly parses a
# drawing once and dxf2sc, dxf2circuit and dxf2template load it (off: none)
WALK_CACHE ?= $(CURDIR)/build/cache
export WALK_CACHE
# Run cells, radiosity and render as shards on Dask (walkdist): a scheduler's
# address (tcp://host:8786), or local for a local cluster of $(JOBS) workers;
# empty: one process as before
DASK_SCHEDULER ?=
dist = $(if $(DASK_SCHEDULER),$(BIN)/walkdist --jobs $(JOBS) $(if $(filter local,$(DASK_SCHEDULER)),,--scheduler $(DASK_SCHEDULER)) $(1),$(BIN)/$(1))
REPORT_FLAGS ?=
RENDER_FLAGS ?=
MKPATH_FLAGS ?=
FPS ?= 30
PYTEST_FLAGS ?=
# The viewer page's npm packages (three.js; the glTF validator the tests run)
WEB := walklib/display/web
WEB_STAMP := $(WEB)/node_modules/.installed
# The browser the viewer's tests drive (Debian's package)
CHROMIUM ?= /usr/bin/chromium

## help: list the targets
.PHONY: help
help:
	@awk '/^## /{sub(/^## /, ""); n = index($$0, ": "); printf "%-36s %s\n", substr($$0, 1, n - 1), substr($$0, n + 2)}' $(MAKEFILE_LIST)

## venv: create .venv with the pinned dependencies and the stages as commands
.PHONY: venv
venv: $(STAMP)
$(STAMP): requirements.lock pyproject.toml
	@if ! [ -x $(BIN)/python ]; then \
	  if ! $(PYTHON) -m venv $(VENV) 2>/dev/null; then \
	    rm -rf $(VENV); \
	    echo "make: $(PYTHON) -m venv failed; installing Debian's python3-venv" >&2; \
	    if [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null; then \
	      apt-get update -qq && apt-get install -y -qq python3-venv >/dev/null; \
	    else \
	      echo "make: run 'apt-get install python3-venv' as root, then make again" >&2; exit 1; \
	    fi; \
	    $(PYTHON) -m venv $(VENV); \
	  fi; \
	fi
	$(BIN)/python -m pip install -q --disable-pip-version-check -r requirements.lock
	$(BIN)/python -m pip install -q --disable-pip-version-check --no-deps --no-build-isolation -e .
	@touch $@

## web: install the viewer page's pinned npm packages (three.js, gltf-validator) into walklib/display/web/node_modules
# Node and npm come from Debian's packages where they are missing (as root).
.PHONY: web
web: $(WEB_STAMP)
$(WEB_STAMP): $(WEB)/package.json $(WEB)/package-lock.json
	@if ! command -v npm >/dev/null; then \
	  if [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null; then \
	    echo "make: npm not found; installing Debian's nodejs and npm" >&2; \
	    apt-get update -qq && apt-get install -y -qq nodejs npm >/dev/null; \
	  else \
	    echo "make: run 'apt-get install nodejs npm' as root, then make again" >&2; exit 1; \
	  fi; \
	fi
	cd $(WEB) && npm ci --no-audit --no-fund --ignore-scripts --loglevel=error
	@touch $@

# Headless Chromium for the viewer's tests, from Debian's package where it is missing (as root)
$(CHROMIUM):
	@if [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null; then \
	  echo "make: $@ not found; installing Debian's chromium" >&2; \
	  apt-get update -qq && apt-get install -y -qq chromium >/dev/null; \
	else \
	  echo "make: run 'apt-get install chromium' as root (or set CHROMIUM=path), then make again" >&2; exit 1; \
	fi
	@test -x $@ || { echo "make: $@ is still missing (set CHROMIUM=path)" >&2; exit 1; }

# ---------------------------------------------------------------- samples

# Each sample's generator writes its DXF, viewer path and luminaire schedule.
# One rule per sample (grouped targets: one run writes them all); the export
# samples (EnergyPlus and ESP-r style) write only their DXF.
define sample_files
$(1) &: $$(dir $$(firstword $(1)))generate.py samples/dxfkit.py | $$(STAMP)
	$$(BIN)/python $$< $$(dir $$@)
endef
$(foreach s,$(SAMPLES),$(eval $(call sample_files,$(foreach e,dxf path lum scmap,samples/$(s)/$(s).$(e)))))
$(foreach s,$(EXPORT_SAMPLES),$(eval $(call sample_files,samples/$(s)/$(s).dxf)))
# The IFC samples: one run writes both schemas' models
$(eval $(call sample_files,$(foreach s,$(IFC_SAMPLES),samples/ifc/$(s).ifc)))
# Greg Ward's test room also writes its measuring points (not in `make samples`)
$(eval $(call sample_files,$(foreach e,dxf path lum scmap points,samples/wardroom/wardroom.$(e))))
# The Ward room divided by full-height partitions (samples/wardroom/partitions.py):
# one run writes every scene's DXF, path, schedule, surface map and points
WARD_SCENES := $(foreach s,fin stub door,samples/wardroom/ward-$(s))
$(foreach e,dxf path lum scmap points,$(WARD_SCENES:%=%.$(e))) &: samples/wardroom/partitions.py samples/wardroom/generate.py samples/dxfkit.py | $(STAMP)
	$(BIN)/python $< $(dir $(firstword $(WARD_SCENES)))
# The hall lit with LM-63 and EULUMDAT fixtures, a model of its own (not in
# `make samples`; make samples/hall/hall-photometric.walk): its DXF, path,
# surface map, schedule and the photometric files that names (luminaires/)
HALL_PHOTOMETRIC := $(foreach e,dxf path lum scmap,samples/hall/hall-photometric.$(e))
$(HALL_PHOTOMETRIC) &: samples/hall/photometric.py samples/hall/generate.py samples/photometry.py samples/dxfkit.py | $(STAMP)
	$(BIN)/python $< $(dir $@)
samples/hall/hall-photometric.repaired.path: samples/hall/hall-photometric.path
	cp $< $@

# ---------------------------------------------------------------- the chain

## MODEL.poly: planar simple polygons from MODEL.dxf (dxf2poly; MODEL.scmap renames surfaces)
%.poly: %.dxf $$(wildcard $$*.scmap) | $(STAMP)
	$(BIN)/dxf2poly $(if $(wildcard $*.scmap),--map $*.scmap) $(DXF2POLY_FLAGS) $< -o $@

## MODEL.sc: surface attributes (dxf2sc; MODEL.scmap, else the NCS/AIA defaults)
%.sc: %.dxf %.poly $$(wildcard $$*.scmap) | $(STAMP)
	$(BIN)/dxf2sc $(if $(wildcard $*.scmap),--map $*.scmap) $(DXF2SC_FLAGS) $*.dxf $*.poly -o $@

## MODEL.circuit: the light circuits and their emitters (dxf2circuit; MODEL.lum is the luminaire schedule)
%.circuit: %.dxf %.poly %.sc $$(wildcard $$*.lum) | $(STAMP)
	$(BIN)/dxf2circuit $(if $(wildcard $*.lum),--schedule $*.lum) $(DXF2CIRCUIT_FLAGS) $*.dxf $*.poly $*.sc -o $@

## MODEL.template: viewpoints, circuit level presets, groups (dxf2template)
%.template: %.dxf %.poly %.circuit | $(STAMP)
	$(BIN)/dxf2template $(DXF2TEMPLATE_FLAGS) --circuit $*.circuit $*.dxf $*.poly -o $@

## PLAN.3d.dxf: the 3D model of the 2D floor plan PLAN.dxf (plan2dxf; PLAN.planmap maps its layers); then PLAN.3d.poly, PLAN.3d.walk, ...
# A 2D plan (dxf2poly exits 3 on it) gets a 3D model beside it, never in
# its place; the chain then runs on PLAN.3d.dxf as on any model.
# (a rule for build/models/ too, reading the shared model itself, which the
# shared models' link rule would otherwise take)
plan2dxf_run = $(BIN)/plan2dxf $(if $(wildcard $(2).planmap),--rules $(2).planmap) $(PLAN2DXF_FLAGS) $(1) -o $@
%.3d.dxf: %.dxf $$(wildcard $$*.planmap) | $(STAMP)
	$(call plan2dxf_run,$<,$*)
build/models/%.3d.dxf: $$(firstword $$(wildcard $(MODELS_DIR)/$$(notdir $$*)/*.dxf)) $$(wildcard build/models/$$*.planmap) | $(STAMP)
	@test -n "$<" || { echo "make: no DXF in $(MODELS_DIR)/$(notdir $*)/" >&2; exit 1; }
	@mkdir -p $(dir $@)
	$(call plan2dxf_run,$<,build/models/$*)
.PRECIOUS: %.3d.dxf build/models/%.3d.dxf

## MODEL.dxf: the 3D DXF of the building information model MODEL.ifc, with its fixture types as MODEL.lum (ifc2dxf); then MODEL.walk, ...
# An IFC model becomes the DXF the chain reads, and its fixture types and
# circuits the schedule beside it; a MODEL.lum that ifc2dxf did not write
# (a hand-made schedule) is kept as it is.
%.dxf %.lum &: %.ifc | $(STAMP)
	@if [ -f $*.lum ] && ! head -n 1 $*.lum | grep -q '"program":"ifc2dxf"'; then \
	  echo "make: $*.lum was not written by ifc2dxf: kept" >&2; \
	  $(BIN)/ifc2dxf $(IFC2DXF_FLAGS) $< -o $*.dxf && touch $*.lum; \
	else \
	  echo "$(BIN)/ifc2dxf $(IFC2DXF_FLAGS) $< --schedule $*.lum -o $*.dxf"; \
	  $(BIN)/ifc2dxf $(IFC2DXF_FLAGS) $< --schedule $*.lum -o $*.dxf; \
	fi
.PRECIOUS: %.dxf %.lum

## MODEL.repaired.poly: MODEL.poly through openings, dedupe and retess (MODEL.open.poly, MODEL.dedupe.poly on the way)
# Repair filters (.poly -> .poly), in the order the pages recommend:
# cut openings out of their walls, resolve overlaps, then make the planar
# subdivision conforming. MODEL.repaired.poly is MODEL.poly repaired.
# (A model made from MODEL.ifc has its openings cut by the IFC geometry
# kernel already: openings finds none in it, --no-defaults --no-insets.)
%.open.poly: %.poly | $(STAMP)
	$(BIN)/openings $(if $(wildcard $*.ifc),--no-defaults --no-insets) $(OPENINGS_FLAGS) $< -o $@
%.dedupe.poly: %.open.poly | $(STAMP)
	$(BIN)/dedupe $(DEDUPE_FLAGS) $< -o $@
%.repaired.poly: %.dedupe.poly | $(STAMP)
	$(BIN)/retess $(RETESS_FLAGS) $< -o $@

# The chain on the repaired model: its surfaces, circuits and template read
# from the DXF against MODEL.repaired.poly (so that area emitters name the
# repaired polygons), its viewer path MODEL's own, or where MODEL.path is
# missing the tour that mkpath makes of the repaired model (MODEL.repaired.tour.path).
# Then MODEL.repaired.cell, .1.patch, .display and .frames follow from the rules below.
%.repaired.sc: %.dxf %.repaired.poly $$(wildcard $$*.scmap) | $(STAMP)
	$(BIN)/dxf2sc $(if $(wildcard $*.scmap),--map $*.scmap) $(DXF2SC_FLAGS) $*.dxf $*.repaired.poly -o $@
%.repaired.circuit: %.dxf %.repaired.poly %.repaired.sc $$(wildcard $$*.lum) | $(STAMP)
	$(BIN)/dxf2circuit $(if $(wildcard $*.lum),--schedule $*.lum) $(DXF2CIRCUIT_FLAGS) $*.dxf $*.repaired.poly $*.repaired.sc -o $@
%.repaired.template: %.dxf %.repaired.poly %.repaired.circuit | $(STAMP)
	$(BIN)/dxf2template $(DXF2TEMPLATE_FLAGS) --circuit $*.repaired.circuit $*.dxf $*.repaired.poly -o $@
# The samples whose generators write a path use it, even before it exists
$(foreach s,$(SAMPLES),samples/$(s)/$(s).repaired.path): %.repaired.path: %.path
	cp $< $@
%.repaired.path: $$(if $$(wildcard $$*.path),$$*.path,$$*.repaired.tour.path)
	cp $< $@

## MODEL.tour.path: a viewer tour through every room that can be walked to, from the cells and portals (mkpath)
mkpath_run = $(BIN)/mkpath $(MKPATH_FLAGS) $(1).partition $(1).cell $(1).poly $(1).sc -o $@
%.tour.path: %.partition %.cell %.poly %.sc | $(STAMP)
	$(call mkpath_run,$*)

## MODEL.partition: the axis-aligned subdivision into cells (partition; PARTITION_FLAGS.MODEL per model)
%.partition: %.poly %.sc | $(STAMP)
	$(BIN)/partition --sc $*.sc $(call partition_flags,$*) $*.poly -o $@

## MODEL.cell, MODEL.s.cell: portals and conservative (sampled) potentially visible sets (cells)
# Potentially visible sets: conservative (MODEL.cell) and sampled (MODEL.s.cell).
%.cell: %.partition %.poly %.sc | $(STAMP)
	$(call dist,cells) --sc $*.sc --jobs $(JOBS) $(CELLS_FLAGS) $*.partition $*.poly -o $@
%.s.cell: %.partition %.poly %.sc | $(STAMP)
	$(call dist,cells) --method sampling --sc $*.sc --jobs $(JOBS) $(CELLS_FLAGS) $*.partition $*.poly -o $@

## MODEL.pvscheck.txt: MODEL.cell against the truth: false-invisible pixels (pvscheck)
# A PVS measured against the truth: false-invisible pixels and overestimate.
%.pvscheck.txt: %.cell %.poly %.sc %.path | $(STAMP)
	$(BIN)/pvscheck --sc $*.sc --path $*.path $*.cell $*.poly -o $@

## MODEL.1.patch: radiosity patches, one solution per circuit (radiosity)
%.1.patch: %.poly %.sc %.circuit %.cell | $(STAMP)
	$(call dist,radiosity) --jobs $(JOBS) --pvs $*.cell $(RADIOSITY_FLAGS) $*.poly $*.sc $*.circuit -o $@

## MODEL.0.patch: the polygons coloured by their patches (coarsen)
%.0.patch: %.1.patch %.poly | $(STAMP)
	$(BIN)/coarsen --poly $*.poly $< -o $@

## MODEL.lit.1.patch: MODEL.1.patch without the patches no light reaches (unlit)
# The paper's third repair program: patches that receive no light dropped.
%.lit.1.patch: %.1.patch | $(STAMP)
	$(BIN)/unlit $< -o $@

## MODEL.ref.jsonl: the radiosity against a Mitsuba 3 reference at sampled patches (refrender)
# Our radiosity against the Mitsuba 3 reference at sampled patch centres.
%.ref.jsonl: %.1.patch %.poly %.sc %.circuit | $(STAMP)
	$(BIN)/refrender $*.poly $*.sc $*.circuit --compare $< --spp 512 -o $@

## MODEL.display, MODEL.flat.display: the hierarchical display file, lit (flat: reflectance as colour) (mkdisplay)
%.display: %.0.patch %.1.patch %.partition %.cell %.template | $(STAMP)
	$(BIN)/mkdisplay $^ -o $@

# A preview display file: reflectance as colour, no radiosity needed.
%.flat.display: %.poly %.sc %.partition %.cell %.template | $(STAMP)
	$(BIN)/mkdisplay --flat $^ -o $@

## MODEL.frames/.done: frames along MODEL.path, the map view and the frame log (render; the sky of MODEL.circuit's daylight beyond the model)
# Frames along the model's viewer path (MODEL.path), the map view and the frame log.
%.frames/.done: %.display %.path | $(STAMP)
	@mkdir -p $*.frames
	$(call dist,render) $(RENDER_FLAGS) $(if $(wildcard $*.circuit),--sky $*.circuit) \
	  $*.display $*.path -o '$*.frames/frame.%04d.png' \
	  --log $*.frames/frames.log --map $*.frames/map.png
	@touch $@

## MODEL.mp4: a video of the frames, H.264 encoded in process (mkvideo; no ffmpeg needed)
%.mp4: %.frames/.done | $(STAMP)
	$(BIN)/mkvideo --fps $(FPS) $*.frames/frame.*.png -o $@

## MODEL.glb: the lit model as glTF 2.0 binary for Blender, three.js, game engines (mkgltf); walkview MODEL walks it live
%.glb: %.display | $(STAMP)
	$(BIN)/mkgltf $< -o $@

## MODEL.walk: everything one model's walkthrough needs from MODEL.dxf (repair, visibility, radiosity, display, frames along MODEL.path or a generated tour, map view)
# Everything one model's walkthrough needs from its DXF: the repaired model
# (MODEL.repaired.*), its visibility, radiosity, display, frames along its
# path (MODEL.path, else the tour mkpath makes) and the map view. Make
# rebuilds only what a changed input requires.
%.walk: %.repaired.cell %.repaired.1.patch %.repaired.0.patch %.repaired.display %.repaired.frames/.done | $(STAMP)
	@touch $@

## MODEL.report/report.md: what accuracy costs in time for one model (REPORT_FLAGS=--quick for a smoke run)
# What accuracy costs in time, for one model (REPORT_FLAGS=--quick for a smoke run).
# The full report compares radiosity with Mitsuba on the hall sample (walkreport --peer).
%.report/report.md: %.poly %.sc %.circuit %.template $$(wildcard $$*.path) stages/walkreport.py $(wildcard walklib/measure/*.py) $(if $(findstring --quick,$(REPORT_FLAGS)),,samples/hall/hall.poly samples/hall/hall.sc samples/hall/hall.circuit) | $(STAMP)
	$(BIN)/walkreport $* --out $*.report \
	  --partition-flags="$(strip $(call partition_flags,$*))" $(REPORT_FLAGS)

# Everything the chain builds for one model.
CHAIN = $(1).poly $(1).sc $(1).circuit $(1).template $(1).partition $(1).cell \
  $(1).1.patch $(1).0.patch $(1).display

## sample: build samples/SAMPLE (default threeroom) through every stage and say where the outputs are
.PHONY: sample
sample: $(call CHAIN,samples/$(SAMPLE)/$(SAMPLE)) samples/$(SAMPLE)/$(SAMPLE).frames/.done
	@for f in $(filter-out %.done,$^); do $(BIN)/walkinfo $$f | head -n 12; echo; done
	@echo "make: outputs are in samples/$(SAMPLE)/: $(notdir $(filter-out %.done,$^))"
	@echo "make: frames, the map view and the frame log are in samples/$(SAMPLE)/$(SAMPLE).frames/"

## samples: build every sample through every stage
.PHONY: samples
samples: $(foreach s,$(SAMPLES),$(call CHAIN,samples/$(s)/$(s)) samples/$(s)/$(s).frames/.done)

## test: run the test suite (PYTEST_FLAGS passes options to pytest)
.PHONY: test
test: $(STAMP) $(WEB_STAMP) $(CHROMIUM)
	WALK_CACHE=off $(BIN)/python -m pytest -n 2 --dist loadgroup -q $(PYTEST_FLAGS)

## fuzz: every stage's main input mutated FUZZ_EXAMPLES times (default 60), under resource limits
.PHONY: fuzz
fuzz: $(STAMP)
	WALK_CACHE=off FUZZ_EXAMPLES=$${FUZZ_EXAMPLES:-60} $(BIN)/python -m pytest -n 2 -q tests/test_fuzz_stages.py tests/test_format_fuzz.py $(PYTEST_FLAGS)

## test-stability: run only the numerical hard cases
.PHONY: test-stability
test-stability: $(STAMP)
	$(BIN)/python -m pytest -q -m stability $(PYTEST_FLAGS)

## bench-import: import throughput (faces/s, peak memory, a second run from the parse cache, ezdxf's share) for the samples and a 200,000-face model
.PHONY: bench-import
bench-import: $(STAMP) $(foreach s,$(SAMPLES),samples/$(s)/$(s).dxf) build/synthetic/synthetic.dxf
	$(BIN)/python tests/benchmarks/bench_import.py --out build/bench \
	  $(foreach s,$(SAMPLES),samples/$(s)/$(s).dxf) build/synthetic/synthetic.dxf \
	  $(wildcard $(MODELS_DIR)/*/*.dxf)

## bench-scale: each stage's time and peak memory on generated buildings of SCALE_SIZES polygons, fitted exponents (build/bench/scale/)
# 10^6 polygons takes hours: make bench-scale SCALE_SIZES=10000,100000,1000000.
# The buildings: samples/synthetic's grid and the office made larger.
SCALE_SIZES ?= 10000,100000
SCALE_BUILDINGS ?= synthetic,office
# CPU seconds a stage may take before that size's chain stops (0: no limit)
SCALE_TIMEOUT ?= 0
.PHONY: bench-scale
bench-scale: $(STAMP)
	$(BIN)/python tests/benchmarks/bench_scale.py --out build/bench/scale --sizes $(SCALE_SIZES) \
	  --buildings $(SCALE_BUILDINGS) --timeout $(SCALE_TIMEOUT)

build/synthetic/synthetic.dxf: samples/synthetic/generate.py samples/dxfkit.py | $(STAMP)
	@mkdir -p $(dir $@)
	$(BIN)/python $< $(dir $@) --faces 200000

## reports: the report (samples/NAME/NAME.report/report.md) of every sample
.PHONY: reports
reports: $(foreach s,$(SAMPLES),samples/$(s)/$(s).report/report.md)

# The shared models with 3D geometry (the 2D plans have no walls to see or light)
MODELS_3D := $(filter $(notdir $(wildcard $(MODELS_DIR)/*)),doe-medium-office frads-open-office)

## reports-all: the reports of every sample and of the shared 3D models (build/models/NAME/NAME.report/)
.PHONY: reports-all
reports-all: reports $(foreach m,$(MODELS_3D),build/models/$(m)/$(m).report/report.md)

## table1: the paper's Table 1 (cells, PVS sizes, speedups, time, memory) for every sample, each method
.PHONY: table1
table1: $(STAMP) $(foreach s,$(SAMPLES),samples/$(s)/$(s).poly samples/$(s)/$(s).sc)
	@mkdir -p build/bench
	@( $(foreach s,$(SAMPLES),$(BIN)/table1 --run samples/$(s)/$(s).poly --sc samples/$(s)/$(s).sc \
	  --methods sampling,conservative,hybrid --jobs $(JOBS) \
	  --partition-flags="$(strip $(call partition_flags,$(s)))" &&) \
	  true ) | tee build/bench/table1.md

## bench-visibility: sample budget against false-invisible pixels, PVS size and time (office, hall)
.PHONY: bench-visibility
bench-visibility: $(STAMP) $(foreach s,office hall,samples/$(s)/$(s).poly samples/$(s)/$(s).sc samples/$(s)/$(s).path samples/$(s)/$(s).partition)
	$(BIN)/python tests/benchmarks/bench_visibility.py --out build/bench office hall

## bench-partition: partition cost and cells for the samples and the shared 3D models
.PHONY: bench-partition
bench-partition: $(STAMP) $(foreach s,$(SAMPLES),samples/$(s)/$(s).poly samples/$(s)/$(s).sc)
	$(BIN)/python tests/benchmarks/bench_partition.py --out build/bench \
	  $(foreach s,$(SAMPLES),samples/$(s)/$(s).poly) \
	  $(wildcard $(MODELS_DIR)/frads-open-office/frads-open-office.dxf $(MODELS_DIR)/doe-medium-office/doe-medium-office.dxf)

## bench-radiosity: residual against shots, error against Mitsuba against time, hall timing against raw Embree
.PHONY: bench-radiosity
bench-radiosity: $(STAMP) $(foreach s,threeroom hall,samples/$(s)/$(s).poly samples/$(s)/$(s).sc samples/$(s)/$(s).circuit)
	$(BIN)/python tests/benchmarks/bench_radiosity.py --out build/bench

WARD := samples/wardroom/wardroom
WARD_REFERENCE_SPP ?= 524288

## ward-reference: remake samples/wardroom/reference.jsonl, Mitsuba 3 at the Ward room's points (minutes)
# The reference is kept in the repository: this target alone remakes it.
.PHONY: ward-reference
ward-reference: $(STAMP) $(WARD).poly $(WARD).sc $(WARD).circuit $(WARD).points
	$(BIN)/python tests/benchmarks/bench_ward.py --model $(WARD) --spp $(WARD_REFERENCE_SPP) \
	  --seed 1 --jobs 2 --make-reference samples/wardroom/reference.jsonl

## shadows-reference: remake the partitioned Ward rooms' references (samples/wardroom/ward-*.reference.jsonl; about 20 minutes each)
.PHONY: shadows-reference
shadows-reference: $(STAMP) $(foreach e,poly sc circuit points,$(WARD_SCENES:%=%.$(e)))
	for s in $(WARD_SCENES); do $(BIN)/python tests/benchmarks/bench_ward.py --model $$s \
	  --spp 131072 --seed 1 --jobs 2 --make-reference $$s.reference.jsonl || exit 1; done

## bench-shadows: the partitioned Ward rooms at each preset and unrefined, against their references: errors near the shadow edges and everywhere
.PHONY: bench-shadows
bench-shadows: $(STAMP) $(foreach e,poly sc circuit points reference.jsonl,$(WARD_SCENES:%=%.$(e)))
	$(BIN)/python tests/benchmarks/bench_shadows.py --out build/bench $(WARD_SCENES)

## bench-circuits: the office's circuits in one radiosity pass against Radiance one circuit at a time (BENCH_CIRCUITS Radiance runs; 0: all, about 45 minutes)
.PHONY: bench-circuits
BENCH_CIRCUITS ?= 0
bench-circuits: $(STAMP) $(foreach e,poly sc circuit cell,samples/office/office.repaired.$(e))
	$(BIN)/python tests/benchmarks/bench_circuits.py --model samples/office/office.repaired --out build/bench --circuits $(BENCH_CIRCUITS)

## bench-ward: ours at each --accuracy preset, Radiance and Mitsuba on Greg Ward's test room: error against time at the same points
.PHONY: bench-ward
bench-ward: $(STAMP) $(WARD).poly $(WARD).sc $(WARD).circuit $(WARD).points samples/wardroom/reference.jsonl
	$(BIN)/python tests/benchmarks/bench_ward.py --model $(WARD) --out build/bench

## bench-walks: every sample and shared model walked from its DXF alone: the lighting chosen and why, exit, time, near-black and saturated pixels, a frame of each
.PHONY: bench-walks
bench-walks: $(STAMP) $(foreach s,$(SAMPLES),$(foreach e,dxf path lum scmap,samples/$(s)/$(s).$(e))) $(foreach s,$(EXPORT_SAMPLES),samples/$(s)/$(s).dxf) $(foreach s,$(IFC_SAMPLES),samples/ifc/$(s).ifc)
	$(BIN)/python tests/benchmarks/bench_walks.py --out build/bench --jobs $(JOBS) \
	  $(foreach s,$(SAMPLES) $(EXPORT_SAMPLES),samples/$(s)/$(s).dxf) \
	  $(foreach s,$(IFC_SAMPLES),samples/ifc/$(s).ifc) $(wildcard $(MODELS_DIR)/*/*.dxf)

## bench-display: compact against full colour encoding (error, bytes) and the cost of per-cell references
.PHONY: bench-display
bench-display: $(STAMP) $(foreach s,$(SAMPLES),samples/$(s)/$(s).display)
	$(BIN)/python tests/benchmarks/bench_display.py --out build/bench $(filter %.display,$^)

## bench-render: coarse frame time with and without the PVS (office) beside the polygon-count speedup
.PHONY: bench-render
bench-render: $(STAMP) samples/office/office.display samples/office/office.path
	@mkdir -p build/bench
	$(BIN)/python tests/benchmarks/bench_render.py samples/office/office.display samples/office/office.path \
	  --plot build/bench/render.png

## bench-repair: what the repair filters change on the samples and the shared models, and their time
.PHONY: bench-repair
bench-repair: $(STAMP) $(foreach s,$(SAMPLES),samples/$(s)/$(s).poly)
	$(BIN)/python tests/benchmarks/bench_repair.py --out build/bench \
	  $(foreach s,$(SAMPLES),samples/$(s)/$(s).poly) $(wildcard $(MODELS_DIR)/*/*.dxf)

# A shared model's DXF, linked into build/models/NAME/ so that the chain's
# outputs land beside it: make build/models/NAME/NAME.walk (or .report/report.md)
build/models/%.dxf: $$(firstword $$(wildcard $(MODELS_DIR)/$$(notdir $$*)/*.dxf))
	@test -n "$<" || { echo "make: no DXF in $(MODELS_DIR)/$(notdir $*)/" >&2; exit 1; }
	@mkdir -p $(dir $@)
	ln -sf $(abspath $<) $@

## models: import every model under $(MODELS_DIR) and summarise it
.PHONY: models
models: $(STAMP)
	@mkdir -p build/models
	@for f in $(MODELS_DIR)/*/*.dxf; do \
	  out=build/models/$$(basename $$f .dxf).poly; echo "== $$f"; \
	  if $(BIN)/dxf2poly $$f -o $$out; then $(BIN)/walkinfo $$out | head -n 12; else echo "(exit $$?)"; fi; \
	done

## git-diff-setup: make git diff (git log -p, git show with --ext-diff) print walkdiff's findings on model files in REPO
# diff.walkthrough.command makes git diff run `walkdiff --git-external` on
# each chain file changed, which prints a `diff --git` header and what
# changed by meaning (the binary display file included); git log -p and
# git show run it with --ext-diff. diff.walkthrough.textconv serves the
# tools that use textconv alone (git log -p and git show without
# --ext-diff, git blame, git diff --no-ext-diff): they diff two
# `walkdiff --textconv` texts. REPO's .gitattributes gains one
# `PATTERN diff=walkthrough` line per pattern it lacks; WALKDIFF is the
# command git runs.
REPO ?=
WALKDIFF ?= $(abspath $(BIN))/walkdiff
GIT_DIFF_PATTERNS := *.poly *.sc *.circuit *.template *.partition *.cell *.0.patch *.1.patch \
  *.display *.path *.scmap *.lum
.PHONY: git-diff-setup
git-diff-setup: | $(STAMP)
	@test -n '$(REPO)' || { echo "make: name the repository: make git-diff-setup REPO=path" >&2; exit 1; }
	git -C '$(REPO)' config diff.walkthrough.command '$(WALKDIFF) --git-external'
	git -C '$(REPO)' config diff.walkthrough.textconv '$(WALKDIFF) --textconv'
	git -C '$(REPO)' config diff.walkthrough.cachetextconv true
	@set -f; top=$$(git -C '$(REPO)' rev-parse --show-toplevel); \
	for p in $(GIT_DIFF_PATTERNS); do \
	  grep -qxF "$$p diff=walkthrough" "$$top/.gitattributes" 2>/dev/null || \
	    echo "$$p diff=walkthrough" >> "$$top/.gitattributes"; \
	done; \
	echo "make: $$top: git diff (git log -p and git show with --ext-diff) prints $(GIT_DIFF_PATTERNS) through walkdiff"

## clean: remove everything the samples and benchmarks built (keeps .venv)
GENERATED := walk ifc ies dxf path lum scmap points poly sc circuit template partition cell patch display glb jsonl txt mp4
.PHONY: clean
clean:
	rm -rf build samples/*/*.frames samples/*/*.report
	rm -f $(filter-out samples/wardroom/reference.jsonl $(WARD_SCENES:%=%.reference.jsonl),$(wildcard $(foreach e,$(GENERATED),samples/*/*.$(e))))

.PRECIOUS: build/models/%.dxf %.frames/.done %.repaired.poly %.repaired.sc %.repaired.circuit %.repaired.template %.repaired.path %.tour.path %.poly %.sc %.circuit %.template %.partition %.cell %.s.cell %.0.patch %.1.patch %.display samples/%.dxf samples/%.path samples/%.lum samples/%.scmap
