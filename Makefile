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
CXXFLAGS += -std=c++17 $(OPT) -g -Wall -Wextra -MMD -MP $(SANFLAGS)
LDFLAGS += $(SANFLAGS)
ENGINE_LIBS := -lcholmod -lspqr -lumfpack -lsuitesparseconfig -lopenblas -lm
SERVER_LIBS := -lmicrohttpd -lcjson -lpthread

ENGINE_SRC := $(wildcard engine/*.c)
ENGINE_OBJ := $(ENGINE_SRC:%.c=$(BUILD)/%.o)
SERVER_SRC := $(wildcard server/*.c)
SERVER_OBJ := $(SERVER_SRC:%.c=$(BUILD)/%.o)
UNIT_SRC := $(wildcard tests/unit/test_*.c)
UNIT_BIN := $(UNIT_SRC:tests/unit/%.c=$(BUILD)/tests/%)
BENCH_SRC := $(wildcard bench/*.c)
BENCH_BIN := $(BENCH_SRC:bench/%.c=$(BUILD)/bench/%)
LIB := $(BUILD)/libmeshd.a
MESHD := $(BUILD)/meshd

.PHONY: all deps test unit cli bench fuzz clean run
all: $(MESHD) $(LIB)

deps:
	@./tools/deps.sh

$(BUILD)/%.o: %.c | deps
	@mkdir -p $(dir $@)
	$(CC) $(CPPFLAGS) $(CFLAGS) -c $< -o $@

$(LIB): $(ENGINE_OBJ)
	@rm -f $@
	ar rcs $@ $^

# proto/problems.json, embedded in the server as a C string
$(BUILD)/gen/problems_json.h: proto/problems.json
	@mkdir -p $(dir $@)
	{ echo 'static const char problems_json[] ='; \
	  sed 's/\\/\\\\/g; s/"/\\"/g; s/^/"/; s/$$/\\n"/' $<; echo ';'; } > $@
$(BUILD)/server/problems.o: $(BUILD)/gen/problems_json.h
$(BUILD)/server/%.o: CPPFLAGS += -I$(BUILD)/gen

$(MESHD): $(SERVER_OBJ) $(LIB)
	$(CC) $(LDFLAGS) -o $@ $(SERVER_OBJ) $(LIB) $(ENGINE_LIBS) $(SERVER_LIBS)

$(BUILD)/tests/%: $(BUILD)/tests/unit/%.o $(LIB)
	@mkdir -p $(dir $@)
	$(CC) $(LDFLAGS) -o $@ $< $(LIB) $(ENGINE_LIBS) -lcmocka

$(BUILD)/bench/%: $(BUILD)/bench/%.o $(LIB)
	@mkdir -p $(dir $@)
	$(CC) $(LDFLAGS) -o $@ $< $(LIB) $(ENGINE_LIBS)

# Every unit test binary, then the CLI tests; one summary line at the end.
test: $(UNIT_BIN) $(MESHD)
	@MESHD=$(MESHD) ./tests/run.sh $(UNIT_BIN)

# The daemon in the foreground, logging to stderr; flags from MESHD_* or ARGS="--workers 4".
run: $(MESHD)
	$(MESHD) serve $(ARGS)

bench: $(BENCH_BIN) $(MESHD)
	@MESHD=$(MESHD) ./bench/run.sh $(BUILD)
	@MESHD=$(MESHD) ./bench/http.sh $(BUILD)

# libFuzzer targets, clang only: `make fuzz FUZZ_TIME=60` runs each for that many seconds.
FUZZ_TIME ?= 60
FUZZ_SRC := $(wildcard tests/fuzz/fuzz_*.c)
FUZZ_BIN := $(FUZZ_SRC:tests/fuzz/%.c=build-fuzz/%)
FUZZ_FLAGS := -std=c11 -O1 -g -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=undefined
build-fuzz/%: tests/fuzz/%.c $(ENGINE_SRC) | deps
	@mkdir -p build-fuzz
	clang $(FUZZ_FLAGS) $(CPPFLAGS) -o $@ $< $(ENGINE_SRC) $(ENGINE_LIBS)
fuzz: $(FUZZ_BIN)
	@for f in $(FUZZ_BIN); do \
	  name=$$(basename $$f); corpus=build-fuzz/corpus-$$name; mkdir -p $$corpus; \
	  echo "fuzz: $$name for $(FUZZ_TIME)s"; \
	  $$f -max_total_time=$(FUZZ_TIME) -max_len=65536 -timeout=10 -rss_limit_mb=2048 \
	      -print_final_stats=1 $$corpus tests/fuzz/seeds/$$name >build-fuzz/$$name.log 2>&1 \
	    || { tail -40 build-fuzz/$$name.log; exit 1; }; \
	  grep -E 'stat::number_of_executed_units' build-fuzz/$$name.log || true; \
	done

clean:
	rm -rf build build-san build-fuzz

-include $(ENGINE_OBJ:.o=.d) $(SERVER_OBJ:.o=.d) $(UNIT_SRC:tests/unit/%.c=$(BUILD)/tests/unit/%.d)
.SECONDARY:
