# meshd build. `make` builds build/meshd and build/libmeshd.a; `make test` runs every test;
# `make test SAN=1` does the same under AddressSanitizer + UBSan (in build-san/).
# Both install missing Debian packages first (`make deps`).

SAN ?= 0
ifeq ($(SAN),1)
BUILD ?= build-san
SANFLAGS := -fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined
else
BUILD ?= build
SANFLAGS :=
endif

CC ?= cc
CXX ?= c++
OPT ?= -O2
CPPFLAGS += -Iengine -I/usr/include/suitesparse -D_GNU_SOURCE
CFLAGS += -std=c11 $(OPT) -g -Wall -Wextra -Wshadow -Wvla -MMD -MP $(SANFLAGS)
# C++23 for engine/io/draco.cc: the engine headers use C11 <stdatomic.h>, which C++ has from C++23
CXXFLAGS += -std=c++2b $(OPT) -g -Wall -Wextra -MMD -MP $(SANFLAGS)
LDFLAGS += $(SANFLAGS)
ENGINE_LIBS := -ldraco -lcholmod -lspqr -lumfpack -lsuitesparseconfig -lopenblas -lm
SERVER_LIBS := -lmicrohttpd -lcjson -lpq -lpthread

# the engine's layers: core (engine/), io/ and solve/ over it, algo/ over those
ENGINE_DIRS := engine engine/io engine/solve engine/algo
ENGINE_SRC := $(wildcard $(ENGINE_DIRS:%=%/*.c))
ENGINE_CXX_SRC := $(wildcard $(ENGINE_DIRS:%=%/*.cc))
ENGINE_OBJ := $(ENGINE_SRC:%.c=$(BUILD)/%.o) $(ENGINE_CXX_SRC:%.cc=$(BUILD)/%.o)
SERVER_SRC := $(wildcard server/*.c)
SERVER_OBJ := $(SERVER_SRC:%.c=$(BUILD)/%.o)
UNIT_SRC := $(wildcard tests/unit/test_*.c)
UNIT_BIN := $(UNIT_SRC:tests/unit/%.c=$(BUILD)/tests/%)
# the fixtures every unit test binary links (tests/unit/testutil.h)
UNIT_UTIL := $(BUILD)/tests/unit/testutil.o
BENCH_SRC := $(wildcard bench/*.c)
BENCH_BIN := $(BENCH_SRC:bench/%.c=$(BUILD)/bench/%)
LIB := $(BUILD)/libmeshd.a
MESHD := $(BUILD)/meshd

.PHONY: all deps test test-unit unit cli bench fuzz clean run web docs screenshot container-test
all: $(MESHD) $(LIB)

deps:
	@./tools/deps.sh

$(BUILD)/%.o: %.c | deps
	@mkdir -p $(dir $@)
	$(CC) $(CPPFLAGS) $(CFLAGS) -c $< -o $@

# engine/io/draco.cc, the one C++ file (over libdraco); everything links with $(CXX) for libstdc++
$(BUILD)/%.o: %.cc | deps
	@mkdir -p $(dir $@)
	$(CXX) $(CPPFLAGS) $(CXXFLAGS) -c $< -o $@

$(LIB): $(ENGINE_OBJ)
	@rm -f $@
	ar rcs $@ $^

# proto/problems.json, embedded in the server as a C string
$(BUILD)/gen/problems_json.h: proto/problems.json
	@mkdir -p $(dir $@)
	{ echo 'static const char problems_json[] ='; \
	  sed 's/\\/\\\\/g; s/"/\\"/g; s/^/"/; s/$$/\\n"/' $<; echo ';'; } > $@
$(BUILD)/server/problems.o: $(BUILD)/gen/problems_json.h
# its slugs as enum problem_type ("not-found" -> PROBLEM_NOT_FOUND, in the file's order,
# then PROBLEM_COUNT) and PROBLEM_SLUGS, the slugs as an initializer in the same order, so a
# misspelled problem does not compile; POSIX awk only (the container build has no python)
$(BUILD)/gen/problems_enum.h: proto/problems.json
	@mkdir -p $(dir $@)
	awk 'BEGIN { q = "\"" } \
	  /"slug"/ { \
	    if (!match($$0, /"slug": *"[a-z][a-z0-9-]*"/)) { \
	      print FILENAME ":" FNR ": no slug of [a-z0-9-] here" | "cat 1>&2"; bad = 1; exit 1 } \
	    s = substr($$0, RSTART, RLENGTH); sub(/^"slug": *"/, "", s); sub(/"$$/, "", s); \
	    c = toupper(s); gsub(/-/, "_", c); n++; slug[n] = s; name[n] = "PROBLEM_" c } \
	  END { if (bad || !n) exit 1; \
	    print "/* Generated from proto/problems.json by the Makefile: do not edit. */"; \
	    print "#ifndef MESHD_GEN_PROBLEMS_ENUM_H"; print "#define MESHD_GEN_PROBLEMS_ENUM_H"; print ""; \
	    print "enum problem_type {"; \
	    for (i = 1; i <= n; i++) print "    " name[i] ", /* " slug[i] " */"; \
	    print "    PROBLEM_COUNT"; print "};"; print ""; \
	    print "#define PROBLEM_SLUGS { \\"; \
	    for (i = 1; i <= n; i++) print "    " q slug[i] q ", \\"; \
	    print "}"; print ""; print "#endif" }' $< > $@.tmp && mv $@.tmp $@
$(SERVER_OBJ): $(BUILD)/gen/problems_enum.h
$(BUILD)/server/%.o: CPPFLAGS += -I$(BUILD)/gen -I/usr/include/postgresql

$(MESHD): $(SERVER_OBJ) $(LIB)
	$(CXX) $(LDFLAGS) -o $@ $(SERVER_OBJ) $(LIB) $(ENGINE_LIBS) $(SERVER_LIBS)

$(BUILD)/tests/%: $(BUILD)/tests/unit/%.o $(UNIT_UTIL) $(LIB)
	@mkdir -p $(dir $@)
	$(CXX) $(LDFLAGS) -o $@ $< $(UNIT_UTIL) $(LIB) $(ENGINE_LIBS) -lcmocka

$(BUILD)/bench/%: $(BUILD)/bench/%.o $(LIB)
	@mkdir -p $(dir $@)
	$(CXX) $(LDFLAGS) -o $@ $< $(LIB) $(ENGINE_LIBS)

# The web viewer (clients/web), bundled by esbuild into $(BUILD)/web, beside the binary,
# where `meshd serve` finds it (see --web-dir). npm ci first when node_modules is missing.
WEB_SRC := $(wildcard clients/web/src/*) clients/web/build.mjs clients/web/package-lock.json
web: $(BUILD)/web/index.html
$(BUILD)/web/index.html: $(WEB_SRC) | deps
	@cd clients/web && { [ -d node_modules ] || npm ci --no-audit --no-fund --loglevel=error; }
	node clients/web/build.mjs $(BUILD)/web

# docs/parameters.md from the operation table (make test checks it is current).
docs: $(MESHD)
	python3 tools/gen_params_doc.py $(MESHD) > docs/parameters.md

# The README's screenshot (docs/img/viewer.png), made by the viewer's end-to-end test.
screenshot: $(MESHD) web
	MESHD=$(MESHD) SCREENSHOT=docs/img/viewer.png node clients/web/test/viewer.test.mjs

# The container (docker/): build the image with podman, run it, run the curl workflow.
container-test: $(MESHD) web
	@MESHD=$(MESHD) ./tests/container/run.sh

# Every unit test binary, then the CLI tests; one summary line at the end.
test: $(UNIT_BIN) $(MESHD) web
	@MESHD=$(MESHD) ./tests/run.sh $(UNIT_BIN)

# The engine's unit tests only (the cmocka binaries, from the project root, where they find
# tests/data): no daemon, no npm, no browser. One summary line as `make test` prints.
# `make deps` installs only the build set here (nothing when it is there): no npm ci.
test-unit: export MESHD_DEPS = build
test-unit: $(UNIT_BIN)
	@./tests/run.sh --unit-only $(UNIT_BIN)

# The daemon in the foreground, logging to stderr; flags from MESHD_* or ARGS="--workers 4";
# the web viewer it serves at / is built first.
run: $(MESHD) web
	$(MESHD) serve $(ARGS)

# The anchors (bench/anchors: CGAL and OpenMesh from Debian, the bench set of tools/deps.sh)
# are built with the benchmarks and run beside them.
ANCHORS := $(addprefix $(BUILD)/bench/,cgal_heat cgal_remesh cgal_ops openmesh_smooth openmesh_decimate)
bench: $(BENCH_BIN) $(MESHD) $(ANCHORS)
	@MESHD=$(MESHD) ./bench/run.sh $(BUILD)
	@MESHD=$(MESHD) ./bench/http.sh $(BUILD)
	@python3 bench/cluster.py $(MESHD) $${MESHD_SHARED_MESHES:-../shared/meshes}

# The anchors: other libraries on the same meshes, in the benchmarks only (never in meshd).
# CGAL's heat method, isotropic remeshing, implicit smoothing and parameterizers:
# header-only CGAL over Eigen (the bench set of tools/deps.sh)
$(BUILD)/bench/cgal_%: bench/anchors/cgal_%.cc
	@MESHD_DEPS=bench ./tools/deps.sh
	@mkdir -p $(dir $@)
	$(CXX) -std=c++17 -O2 -DNDEBUG -DCGAL_EIGEN3_ENABLED -I/usr/include/eigen3 $< -o $@ -lgmp -lmpfr

# OpenMesh's smoother and decimater (Debian's libopenmesh-dev: shared libraries)
$(BUILD)/bench/openmesh_%: bench/anchors/openmesh_%.cc
	@MESHD_DEPS=bench ./tools/deps.sh
	@mkdir -p $(dir $@)
	$(CXX) -std=c++11 -O2 -DNDEBUG -D_USE_MATH_DEFINES $< -o $@ -lOpenMeshTools -lOpenMeshCore

# libFuzzer targets, clang only: `make fuzz FUZZ_TIME=60` runs each for that many seconds,
# from a random seed unless FUZZ_SEED=N (CI fixes one; the path still follows the machine's
# speed, so a CI run need not repeat a developer's: CI found the Draco writer's 4 GB
# integer table from seed 1 that two local runs did not; finding new inputs is the job of
# long random runs, docs/draco.md).
# -timeout=30: libdraco 1.5 decodes some crafted files of a few KB for ~8 s (a count read
# from the file drives a loop, docs/draco.md); that is the library's bound, not a hang.
FUZZ_TIME ?= 60
FUZZ_SEED ?= 0
FUZZ_SRC := $(wildcard tests/fuzz/fuzz_*.c)
FUZZ_BIN := $(FUZZ_SRC:tests/fuzz/%.c=build-fuzz/%)
FUZZ_FLAGS := -std=c11 -O1 -g -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=undefined
FUZZ_CXX_OBJ := $(ENGINE_CXX_SRC:engine/%.cc=build-fuzz/engine/%.o)
build-fuzz/engine/%.o: engine/%.cc $(wildcard $(ENGINE_DIRS:%=%/*.h)) | deps
	@mkdir -p $(dir $@)
	clang++ -std=c++2b -O1 -g -fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=undefined \
	  $(CPPFLAGS) -c $< -o $@
build-fuzz/%: tests/fuzz/%.c $(ENGINE_SRC) $(FUZZ_CXX_OBJ) | deps
	@mkdir -p build-fuzz
	clang $(FUZZ_FLAGS) -fsanitize-link-c++-runtime $(CPPFLAGS) -o $@ $< $(ENGINE_SRC) $(FUZZ_CXX_OBJ) \
	  $(ENGINE_LIBS) -lstdc++
fuzz: $(FUZZ_BIN)
	@for f in $(FUZZ_BIN); do \
	  name=$$(basename $$f); corpus=build-fuzz/corpus-$$name; mkdir -p $$corpus; \
	  echo "fuzz: $$name for $(FUZZ_TIME)s"; \
	  $$f -max_total_time=$(FUZZ_TIME) -seed=$(FUZZ_SEED) -max_len=65536 -timeout=30 -rss_limit_mb=2048 \
	      -print_final_stats=1 $$corpus tests/fuzz/seeds/$$name >build-fuzz/$$name.log 2>&1 \
	    || { tail -40 build-fuzz/$$name.log; exit 1; }; \
	  grep -E 'stat::number_of_executed_units' build-fuzz/$$name.log || true; \
	done

clean:
	rm -rf build build-san build-fuzz

-include $(ENGINE_OBJ:.o=.d) $(SERVER_OBJ:.o=.d) $(UNIT_SRC:tests/unit/%.c=$(BUILD)/tests/unit/%.d) \
  $(UNIT_UTIL:.o=.d)
.SECONDARY:
