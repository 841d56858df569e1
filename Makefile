# SPDX-License-Identifier: MIT
# havtune: the only build entry. `make`, `make run`, `make check`, `make bench`, `make install`.
#
# Layout: dsp/*.c -> build/libhavdsp.a (pure computation); clients/common/*.c -> build/libhavcli.a
# (file I/O shared by the tools); clients/<prog>.c -> build/bin/<prog>; tests/test_<mod>.c ->
# build/tests/test_<mod> (Criterion), with tests/support/*.c linked into each.

PREFIX       ?= /usr/local
DESTDIR      ?=
BUILD        ?= build
OPTIMIZATION ?= -O2
CC           ?= cc
PYTHON       ?= /usr/bin/python3
DATADIR      ?= $(PREFIX)/share/havtune

WARN   = -std=c11 -Wall -Wextra -Wconversion -Wshadow -Wstrict-prototypes -Wmissing-prototypes
ifneq ($(CI),)
WARN  += -Werror
endif
PKGS      = fftw3 sndfile inih cairo
PKG_CFLAGS := $(shell pkg-config --cflags $(PKGS) 2>/dev/null)
PKG_LIBS   := $(shell pkg-config --libs $(PKGS) 2>/dev/null)
CPPFLAGS += -D_GNU_SOURCE -Idsp -Iclients/common -Itests/support -I$(BUILD)/gen \
	    -DHAV_DATADIR=\"$(DATADIR)\"
CFLAGS   ?= $(OPTIMIZATION) -g
CFLAGS   += $(WARN) $(PKG_CFLAGS) -MMD -MP -pthread
LDLIBS   += $(PKG_LIBS) -lm -pthread

DSP_SRC  := $(wildcard dsp/*.c)
CLI_SRC  := $(wildcard clients/common/*.c)
PROG_SRC := $(wildcard clients/*.c)
TEST_SRC := $(wildcard tests/test_*.c)
BENCH_SRC:= $(wildcard bench/*.c)
SUP_SRC  := $(wildcard tests/support/*.c)

DSP_OBJ  := $(DSP_SRC:%.c=$(BUILD)/obj/%.o)
CLI_OBJ  := $(CLI_SRC:%.c=$(BUILD)/obj/%.o)
SUP_OBJ  := $(SUP_SRC:%.c=$(BUILD)/obj/%.o)
PROGS    := $(PROG_SRC:clients/%.c=$(BUILD)/bin/%)
TESTS    := $(TEST_SRC:tests/%.c=$(BUILD)/tests/%)
BENCHES  := $(BENCH_SRC:bench/%.c=$(BUILD)/bench/%)
LIBDSP   := $(BUILD)/libhavdsp.a
LIBCLI   := $(BUILD)/libhavcli.a

# Tests count the allocations made by our own objects (tests/support/alloc_count.c).
TEST_LDFLAGS = -Wl,--wrap=malloc,--wrap=calloc,--wrap=realloc,--wrap=free

.PHONY: all deps run check unit integ bench install uninstall asan clean demo
# Objects made through the pattern chains are kept (not deleted as intermediates and rebuilt).
.SECONDARY:
all: $(PROGS) $(TESTS) $(BENCHES)

deps:
	@scripts/deps.sh

$(BUILD)/obj/%.o: %.c
	@mkdir -p $(@D)
	$(CC) $(CPPFLAGS) $(CFLAGS) -c $< -o $@

$(LIBDSP): $(DSP_OBJ)
	@mkdir -p $(@D)
	$(AR) rcs $@ $^
$(LIBCLI): $(CLI_OBJ)
	@mkdir -p $(@D)
	$(AR) rcs $@ $^

$(BUILD)/bin/%: $(BUILD)/obj/clients/%.o $(LIBCLI) $(LIBDSP)
	@mkdir -p $(@D)
	$(CC) $(LDFLAGS) $^ $(LDLIBS) -o $@

$(BUILD)/tests/%: $(BUILD)/obj/tests/%.o $(SUP_OBJ) $(LIBCLI) $(LIBDSP)
	@mkdir -p $(@D)
	$(CC) $(LDFLAGS) $(TEST_LDFLAGS) $^ $(LDLIBS) -lcriterion -o $@

$(BUILD)/bench/%: $(BUILD)/obj/bench/%.o $(LIBCLI) $(LIBDSP)
	@mkdir -p $(@D)
	$(CC) $(LDFLAGS) $^ $(LDLIBS) -o $@

# `make demo`: a recording made by the project's own twin (havsim), replayed offline.
DEMO := $(BUILD)/demo/drill-demo.wav
$(DEMO): $(BUILD)/bin/havsim scenarios/demo.ini
	@mkdir -p $(@D)
	$(BUILD)/bin/havsim run --scenario scenarios/demo.ini --seed 7 --out $@
demo: deps
	@$(MAKE) --no-print-directory all $(DEMO)
	$(BUILD)/bin/havreplay --range 2000 --exposure-time 2.5h --track $(DEMO)

# `make run`: havd on its simulation with the live view (see run-havd below).
run: run-havd

check: deps
	@$(MAKE) --no-print-directory all
	@BUILD=$(BUILD) PYTHON=$(PYTHON) tests/run.sh

unit: all
	@BUILD=$(BUILD) PYTHON=$(PYTHON) tests/run.sh --unit

bench: deps
	@$(MAKE) --no-print-directory all
	@BUILD=$(BUILD) PYTHON=$(PYTHON) bench/run.sh

asan:
	LSAN_OPTIONS=suppressions=$(CURDIR)/tests/support/lsan.supp \
	$(MAKE) BUILD=build/asan OPTIMIZATION="-O1 -fno-omit-frame-pointer -fsanitize=address,undefined -fno-sanitize-recover=undefined" \
		LDFLAGS="-fsanitize=address,undefined" check

install: $(PROGS)
	install -d $(DESTDIR)$(PREFIX)/bin $(DESTDIR)$(DATADIR)/scenarios
	install -m 0755 $(PROGS) $(DESTDIR)$(PREFIX)/bin/
	install -m 0644 scenarios/*.ini $(DESTDIR)$(DATADIR)/scenarios/

uninstall:
	rm -f $(PROGS:$(BUILD)/bin/%=$(DESTDIR)$(PREFIX)/bin/%)
	rm -rf $(DESTDIR)$(DATADIR)

clean:
	rm -rf $(BUILD)

-include $(shell find $(BUILD)/obj -name '*.d' 2>/dev/null)

# --- havd (daemon/, idl/): idlc output in $(BUILD)/gen; CycloneDDS and libsystemd only here ---
IDL_SRC    := $(wildcard idl/*.idl)
GEN_C      := $(IDL_SRC:idl/%.idl=$(BUILD)/gen/%.c)
GEN_H      := $(GEN_C:.c=.h)
GEN_OBJ    := $(GEN_C:$(BUILD)/gen/%.c=$(BUILD)/obj/gen/%.o)
HAVD_SRC   := $(filter-out daemon/havd.c,$(wildcard daemon/*.c))
HAVD_OBJ   := $(HAVD_SRC:%.c=$(BUILD)/obj/%.o)
LIBHAVD    := $(BUILD)/libhavd.a
HAVD       := $(BUILD)/bin/havd
HAVD_TESTS := $(BUILD)/tests/test_shm $(BUILD)/tests/test_journal $(BUILD)/tests/test_config \
	      $(BUILD)/tests/test_state
HAVD_TOOLS := $(BUILD)/tests/havfeed
DDS_CFLAGS := $(shell pkg-config --cflags CycloneDDS libsystemd 2>/dev/null)
DDS_LIBS   := $(shell pkg-config --libs CycloneDDS libsystemd 2>/dev/null)
HAVD_LIBS   = $(LIBHAVD) $(LIBCLI) $(LIBDSP) $(DDS_LIBS)
HAVD_USERS := $(HAVD_OBJ) $(BUILD)/obj/daemon/havd.o $(BUILD)/obj/clients/havctl.o \
	      $(BUILD)/obj/clients/havtop.o \
	      $(HAVD_TESTS:$(BUILD)/tests/%=$(BUILD)/obj/tests/%.o) $(BUILD)/obj/tests/integ/havfeed.o
all: $(HAVD) $(HAVD_TOOLS)
$(HAVD_USERS): CPPFLAGS += -Idaemon $(DDS_CFLAGS)
$(HAVD_USERS): | $(GEN_H)
$(BUILD)/gen/%.c $(BUILD)/gen/%.h: idl/%.idl
	@mkdir -p $(@D)
	idlc -x final -o $(BUILD)/gen $<
$(BUILD)/obj/gen/%.o: $(BUILD)/gen/%.c
	@mkdir -p $(@D)
	$(CC) $(CPPFLAGS) $(DDS_CFLAGS) $(CFLAGS) -c $< -o $@
$(LIBHAVD): $(HAVD_OBJ) $(GEN_OBJ)
	@mkdir -p $(@D)
	$(AR) rcs $@ $^
$(HAVD): $(BUILD)/obj/daemon/havd.o $(LIBHAVD) $(LIBCLI) $(LIBDSP)
	@mkdir -p $(@D)
	$(CC) $(LDFLAGS) $^ $(LDLIBS) $(HAVD_LIBS) -o $@
$(BUILD)/bin/havctl $(BUILD)/bin/havtop $(HAVD_TESTS): $(LIBHAVD)
$(BUILD)/bin/havctl $(BUILD)/bin/havtop $(HAVD_TESTS): LDLIBS += $(HAVD_LIBS)
$(BUILD)/bin/havtop: LDLIBS += $(shell pkg-config --libs ncurses 2>/dev/null || echo -lncurses)
$(HAVD_TOOLS): $(BUILD)/obj/tests/integ/havfeed.o $(LIBCLI) $(LIBDSP)
	@mkdir -p $(@D)
	$(CC) $(LDFLAGS) $^ $(LDLIBS) -o $@
# `make run-havd`: havd on its simulation in the foreground, one line per device per second,
# on the project's loopback-only DDS configuration unless CYCLONEDDS_URI is set; Ctrl-C stops.
.PHONY: run-havd install-havd
run-havd: deps
	@$(MAKE) --no-print-directory $(HAVD) $(BUILD)/bin/havctl
	@mkdir -p $(BUILD)/run/state $(BUILD)/run/rt
	CYCLONEDDS_URI=$${CYCLONEDDS_URI:-file://$(CURDIR)/dds/loopback.xml} \
	HAV_DDS_TAG=$${HAV_DDS_TAG:-run-$$(hostname)-$$$$} \
	$(HAVD) --sim --live --state-dir $(BUILD)/run/state --runtime-dir $(BUILD)/run/rt
install: install-havd
install-havd: $(HAVD)
	install -d $(DESTDIR)$(PREFIX)/bin $(DESTDIR)$(PREFIX)/lib/systemd/system \
		$(DESTDIR)$(PREFIX)/lib/sysusers.d $(DESTDIR)$(PREFIX)/share/havtune
	install -m 0755 $(HAVD) $(DESTDIR)$(PREFIX)/bin/
	sed 's|/usr/local/bin/|$(PREFIX)/bin/|g' systemd/havd.service > $(DESTDIR)$(PREFIX)/lib/systemd/system/havd.service
	chmod 0644 $(DESTDIR)$(PREFIX)/lib/systemd/system/havd.service
	install -m 0644 systemd/havd-sysusers.conf $(DESTDIR)$(PREFIX)/lib/sysusers.d/havd.conf
	install -m 0644 systemd/havd.conf $(DESTDIR)$(PREFIX)/share/havtune/havd.conf.example
