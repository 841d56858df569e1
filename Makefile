# SPDX-License-Identifier: MIT
# havtune: the only build entry. `make`, `make run`, `make check`, `make bench`, `make install`;
# `make help` lists every target and the variables they take.
#
# Layers, each with only the include paths it needs (the graph runs one way):
#   dsp/*.c      -> build/libhavdsp.a     pure computation                      -Idsp
#   lib/*.c, idl -> build/lib/libhavtune  the public contract (include/havtune)  -Iinclude
#   common/*.c   -> build/libhavcommon.a  file I/O and CLI code of the programs  + -Idsp -Icommon
#   daemon/*.c   -> build/libhavd.a + build/bin/havd                            + -Idaemon
#   clients/*.c  -> build/bin/<prog>
#   tests/test_<mod>.c -> build/tests/test_<mod> (Criterion; tests/support linked in)
# libhavtune is a shared library (SONAME libhavtune.so.$(SOVERSION), only its public API
# exported) for third parties, and a static archive for the project's own programs.

VERSION      := 0.1.0
SOVERSION    := 0
PREFIX       ?= /usr/local
DESTDIR      ?=
BUILD        ?= build
OPTIMIZATION ?= -O2
CC           ?= cc
PYTHON       ?= /usr/bin/python3
BINDIR       ?= $(PREFIX)/bin
LIBDIR       ?= $(PREFIX)/lib
INCLUDEDIR   ?= $(PREFIX)/include
DATADIR      ?= $(PREFIX)/share/havtune
MANDIR       ?= $(PREFIX)/share/man
UNITDIR      ?= $(PREFIX)/lib/systemd/system
SYSUSERSDIR  ?= $(PREFIX)/lib/sysusers.d
SYSCONFDIR   ?= /etc

WARN   = -std=c11 -Wall -Wextra -Wconversion -Wshadow -Wstrict-prototypes -Wmissing-prototypes
ifneq ($(CI),)
WARN  += -Werror
endif
# libcrypto: common/ddssec.c, the DDS Security pre-flight check every DDS program runs; zlib:
# dsp/crc32.c, the CRC-32 of the persisted records and state blobs.
PKGS        = fftw3 sndfile inih cairo libcrypto zlib
PKG_CFLAGS := $(shell pkg-config --cflags $(PKGS) 2>/dev/null)
PKG_LIBS   := $(shell pkg-config --libs $(PKGS) 2>/dev/null)
DDS_CFLAGS := $(shell pkg-config --cflags CycloneDDS 2>/dev/null)
DDS_LIBS   := $(shell pkg-config --libs CycloneDDS 2>/dev/null || echo -lddsc)
SD_LIBS    := $(shell pkg-config --libs libsystemd 2>/dev/null || echo -lsystemd)
CURSES_LIBS:= $(shell pkg-config --libs ncurses 2>/dev/null || echo -lncurses)
ALSA_CFLAGS:= $(shell pkg-config --cflags alsa 2>/dev/null)
ALSA_LIBS  := $(shell pkg-config --libs alsa 2>/dev/null || echo -lasound)
MHD_LIBS   := $(shell pkg-config --libs libmicrohttpd 2>/dev/null || echo -lmicrohttpd)
# SQLite: common/records.c, havfleet's exposure record store (and its tests).
SQLITE_CFLAGS := $(shell pkg-config --cflags sqlite3 2>/dev/null)
SQLITE_LIBS   := $(shell pkg-config --libs sqlite3 2>/dev/null || echo -lsqlite3)
SODIUM_LIBS := $(shell pkg-config --libs libsodium 2>/dev/null || echo -lsodium)
# The build's own flags are added also to a CFLAGS/CPPFLAGS given on the command line
# (dpkg-buildflags' hardening flags, `make CFLAGS=...`), never replaced by it.
override CPPFLAGS += -D_GNU_SOURCE
CFLAGS     ?= $(OPTIMIZATION) -g
override CFLAGS   += $(WARN) -MMD -MP -pthread
LDLIBS     += -lm -pthread

INC_DSP    := -Idsp
INC_LIB    := -Iinclude -I$(BUILD)/gen $(DDS_CFLAGS)
INC_COMMON := -Idsp -Icommon -Iinclude -I$(BUILD)/gen $(PKG_CFLAGS) $(DDS_CFLAGS) \
	      $(ALSA_CFLAGS) $(SQLITE_CFLAGS) -DHAV_DATADIR=\"$(DATADIR)\"
INC_DAEMON := $(INC_COMMON) -Idaemon
INC_TESTS  := $(INC_DAEMON) -Itests

DSP_SRC    := $(wildcard dsp/*.c)
LIB_SRC    := $(wildcard lib/*.c)
COMMON_SRC := $(wildcard common/*.c)
DAEMON_SRC := $(filter-out daemon/havd.c,$(wildcard daemon/*.c))
PROG_SRC   := $(wildcard clients/*.c)
TEST_SRC   := $(wildcard tests/test_*.c)
BENCH_SRC  := $(wildcard bench/*.c)
SUP_SRC    := $(wildcard tests/support/*.c)
IDL_SRC    := idl/havtune.idl
GEN_C      := $(BUILD)/gen/havtune/havtune.c
GEN_H      := $(BUILD)/gen/havtune/havtune.h

DSP_OBJ    := $(DSP_SRC:%.c=$(BUILD)/obj/%.o)
LIB_OBJ    := $(LIB_SRC:%.c=$(BUILD)/obj/%.o) $(BUILD)/obj/gen/havtune/havtune.o
COMMON_OBJ := $(COMMON_SRC:%.c=$(BUILD)/obj/%.o)
DAEMON_OBJ := $(DAEMON_SRC:%.c=$(BUILD)/obj/%.o)
SUP_OBJ    := $(SUP_SRC:%.c=$(BUILD)/obj/%.o)
# A program is clients/<prog>.c, or a folder clients/<prog>/ with a main.c (one file per part).
DIR_PROGS  := $(patsubst clients/%/main.c,%,$(wildcard clients/*/main.c))
PROGS      := $(PROG_SRC:clients/%.c=$(BUILD)/bin/%) $(DIR_PROGS:%=$(BUILD)/bin/%) $(BUILD)/bin/havd
# Programs that are scripts (scripts/<prog>): the build copy finds its templates in the tree,
# the installed one in $(DATADIR) (@TEMPLATES@ in the script).
SCRIPT_PROGS := $(BUILD)/bin/havpki
PROGS      += $(SCRIPT_PROGS)
MAN_PAGES  := $(wildcard man/*.[1-8])
TESTS      := $(TEST_SRC:tests/%.c=$(BUILD)/tests/%) $(BUILD)/tests/havfeed \
	      $(BUILD)/tests/fleetfeed $(BUILD)/tests/setpub
# The ALSA device of the havacq tests: a paced capture PCM (an alsa-lib ioplug plugin) that
# overruns like hardware when its reader stalls; loaded through the tests' ALSA configuration.
ACQ_TICK   := $(BUILD)/tests/alsa/libasound_module_pcm_havtick.so
BENCHES    := $(BENCH_SRC:bench/%.c=$(BUILD)/bench/%)
LIBDSP     := $(BUILD)/libhavdsp.a
LIBCOMMON  := $(BUILD)/libhavcommon.a
LIBHAVD    := $(BUILD)/libhavd.a
LIBHAVTUNE_A  := $(BUILD)/lib/libhavtune.a
LIBHAVTUNE_SO := $(BUILD)/lib/libhavtune.so.$(VERSION)
PCFILE     := $(BUILD)/lib/havtune.pc

# Tests count the allocations made by our own objects (tests/support/alloc_count.c).
TEST_LDFLAGS = -Wl,--wrap=malloc,--wrap=calloc,--wrap=realloc,--wrap=free

.PHONY: all deps run check unit bench install uninstall asan clean demo lib progs deb cross-check \
	fuzz fuzz-build fuzz-bins help soak
# Objects made through the pattern chains are kept (not deleted as intermediates and rebuilt).
.SECONDARY:
all: $(PROGS) $(TESTS) $(BENCHES) $(ACQ_TICK) lib
lib: $(LIBHAVTUNE_SO) $(LIBHAVTUNE_A) $(PCFILE)
progs: $(PROGS)

deps:
	@scripts/deps.sh

# --- objects, one rule per layer ---
$(BUILD)/obj/dsp/%.o: dsp/%.c
	@mkdir -p $(@D)
	$(CC) $(CPPFLAGS) $(INC_DSP) $(PKG_CFLAGS) $(CFLAGS) -c $< -o $@
# The contract library: position independent, everything hidden but HAV_API.
$(BUILD)/obj/lib/%.o: lib/%.c | $(GEN_H)
	@mkdir -p $(@D)
	$(CC) $(CPPFLAGS) $(INC_LIB) $(CFLAGS) -fPIC -fvisibility=hidden -c $< -o $@
$(BUILD)/obj/gen/%.o: $(BUILD)/gen/%.c
	@mkdir -p $(@D)
	$(CC) $(CPPFLAGS) $(INC_LIB) $(CFLAGS) -fPIC -c $< -o $@
$(BUILD)/obj/common/%.o: common/%.c | $(GEN_H)
	@mkdir -p $(@D)
	$(CC) $(CPPFLAGS) $(INC_COMMON) $(CFLAGS) -c $< -o $@
$(BUILD)/obj/daemon/%.o: daemon/%.c | $(GEN_H)
	@mkdir -p $(@D)
	$(CC) $(CPPFLAGS) $(INC_DAEMON) $(CFLAGS) -c $< -o $@
$(BUILD)/obj/clients/%.o: clients/%.c | $(GEN_H)
	@mkdir -p $(@D)
	$(CC) $(CPPFLAGS) $(INC_COMMON) $(CFLAGS) -c $< -o $@
$(BUILD)/obj/tests/%.o: tests/%.c | $(GEN_H)
	@mkdir -p $(@D)
	$(CC) $(CPPFLAGS) $(INC_TESTS) $(CFLAGS) -c $< -o $@
$(BUILD)/obj/bench/%.o: bench/%.c | $(GEN_H)
	@mkdir -p $(@D)
	$(CC) $(CPPFLAGS) $(INC_COMMON) $(CFLAGS) -c $< -o $@

# idlc output (never committed): the DDS types of the contract, built into libhavtune.
# The IDL states each type's extensibility itself, so idlc gets no -x default.
$(GEN_C) $(GEN_H) &: $(IDL_SRC)
	@mkdir -p $(BUILD)/gen/havtune
	idlc -o $(BUILD)/gen/havtune $<

# The roles' grants (dds/secure/roles) as the C table of common/roles.c; written whole or not
# at all, so a bad row never leaves a half table behind.
ROLES_H    := $(BUILD)/gen/hav_roles.h
$(ROLES_H): dds/secure/roles scripts/roles-h.awk
	@mkdir -p $(@D)
	awk -f scripts/roles-h.awk $< > $@.tmp && mv $@.tmp $@
$(BUILD)/obj/common/roles.o: $(ROLES_H)

# --- archives and the shared library ---
$(LIBDSP): $(DSP_OBJ)
$(LIBCOMMON): $(COMMON_OBJ)
$(LIBHAVD): $(DAEMON_OBJ)
$(LIBHAVTUNE_A): $(LIB_OBJ)
$(LIBDSP) $(LIBCOMMON) $(LIBHAVD) $(LIBHAVTUNE_A):
	@mkdir -p $(@D)
	rm -f $@
	$(AR) rcs $@ $^
$(LIBHAVTUNE_SO): $(LIB_OBJ) lib/libhavtune.map
	@mkdir -p $(@D)
	$(CC) -shared -Wl,-soname,libhavtune.so.$(SOVERSION) -Wl,--version-script=lib/libhavtune.map \
		-Wl,--no-undefined $(LDFLAGS) $(LIB_OBJ) $(DDS_LIBS) -o $@
	ln -sf libhavtune.so.$(VERSION) $(BUILD)/lib/libhavtune.so.$(SOVERSION)
	ln -sf libhavtune.so.$(SOVERSION) $(BUILD)/lib/libhavtune.so
# The pkg-config file of the installed library (paths as configured here).
$(PCFILE): lib/havtune.pc.in Makefile
	@mkdir -p $(@D)
	sed -e 's|@PREFIX@|$(PREFIX)|; s|@LIBDIR@|$(LIBDIR)|; s|@INCLUDEDIR@|$(INCLUDEDIR)|' \
	    -e 's|@DATADIR@|$(DATADIR)|; s|@VERSION@|$(VERSION)|' $< > $@

# --- programs: each links only the layers it uses ---
PROG_LIBS := $(LIBCOMMON) $(LIBHAVTUNE_A) $(LIBDSP)
$(BUILD)/bin/havd: $(BUILD)/obj/daemon/havd.o $(LIBHAVD) $(PROG_LIBS)
	@mkdir -p $(@D)
	$(CC) $(LDFLAGS) $^ $(PKG_LIBS) $(DDS_LIBS) $(SD_LIBS) $(LDLIBS) -o $@
$(BUILD)/bin/havtop: EXTRA_LIBS = $(DDS_LIBS) $(CURSES_LIBS)
$(BUILD)/bin/havctl: EXTRA_LIBS = $(DDS_LIBS)
$(BUILD)/bin/havfleet: EXTRA_LIBS = $(DDS_LIBS) $(SD_LIBS) $(SQLITE_LIBS)
$(BUILD)/bin/havweb: EXTRA_LIBS = $(DDS_LIBS) $(SD_LIBS) $(MHD_LIBS) $(SODIUM_LIBS) $(SQLITE_LIBS)
$(BUILD)/bin/havvalve: EXTRA_LIBS = $(DDS_LIBS) $(SD_LIBS)
$(BUILD)/bin/havacq: EXTRA_LIBS = $(ALSA_LIBS) $(SD_LIBS)
$(BUILD)/bin/%: $(BUILD)/obj/clients/%.o $(PROG_LIBS)
	@mkdir -p $(@D)
	$(CC) $(LDFLAGS) $^ $(PKG_LIBS) $(EXTRA_LIBS) $(LDLIBS) -o $@
define hav_dir_prog
$(BUILD)/bin/$(1): $(patsubst %.c,$(BUILD)/obj/%.o,$(wildcard clients/$(1)/*.c)) $(PROG_LIBS)
	@mkdir -p $$(@D)
	$$(CC) $$(LDFLAGS) $$^ $$(PKG_LIBS) $$(EXTRA_LIBS) $$(LDLIBS) -o $$@
endef
$(foreach p,$(DIR_PROGS),$(eval $(call hav_dir_prog,$(p))))
$(SCRIPT_PROGS): $(BUILD)/bin/%: scripts/%
	@mkdir -p $(@D)
	sed 's|@TEMPLATES@|$(CURDIR)/dds/secure|' $< > $@ && chmod 0755 $@
TEST_LIBS := $(LIBHAVD) $(PROG_LIBS)
# havacq's pure parts (all but its main and its ALSA backend) in its unit tests test_acq_*.
ACQ_TEST_OBJ := $(patsubst %.c,$(BUILD)/obj/%.o,$(filter-out clients/havacq/main.c \
	clients/havacq/alsa.c,$(wildcard clients/havacq/*.c)))
$(filter $(BUILD)/tests/test_acq_%,$(TESTS)): $(ACQ_TEST_OBJ)
# havsim's scoring figures in test_simmetrics.
$(BUILD)/tests/test_simmetrics: $(BUILD)/obj/clients/havsim/metrics.o
# havweb's configuration, user file, model and history (not its main and its HTTP side) in
# test_web.
$(BUILD)/tests/test_web: $(BUILD)/obj/clients/havweb/config.o $(BUILD)/obj/clients/havweb/dds.o \
	$(BUILD)/obj/clients/havweb/users.o $(BUILD)/obj/clients/havweb/history.o
$(BUILD)/tests/test_web: LDLIBS += $(SODIUM_LIBS)
$(ACQ_TICK): tests/integ/alsa_havtick.c
	@mkdir -p $(@D)
	$(CC) $(CPPFLAGS) -DPIC $(ALSA_CFLAGS) $(CFLAGS) -fPIC -shared $< \
		$(LDFLAGS) $(ALSA_LIBS) -o $@
$(BUILD)/tests/havfeed: $(BUILD)/obj/tests/integ/havfeed.o $(PROG_LIBS)
	@mkdir -p $(@D)
	$(CC) $(LDFLAGS) $^ $(PKG_LIBS) $(LDLIBS) -o $@
$(BUILD)/tests/fleetfeed: $(BUILD)/obj/tests/integ/fleetfeed.o $(PROG_LIBS)
	@mkdir -p $(@D)
	$(CC) $(LDFLAGS) $^ $(PKG_LIBS) $(DDS_LIBS) $(LDLIBS) -o $@
# tests/integ/havvalve.sh's set-point publisher (the contract's topic and QoS)
$(BUILD)/tests/setpub: $(BUILD)/obj/tests/integ/setpub.o $(LIBHAVTUNE_A)
	@mkdir -p $(@D)
	$(CC) $(LDFLAGS) $^ $(DDS_LIBS) $(LDLIBS) -o $@
$(BUILD)/tests/%: $(BUILD)/obj/tests/%.o $(SUP_OBJ) $(TEST_LIBS)
	@mkdir -p $(@D)
	$(CC) $(LDFLAGS) $(TEST_LDFLAGS) $(filter %.o,$^) $(filter-out %.o,$^) $(PKG_LIBS) \
		$(DDS_LIBS) $(SD_LIBS) $(SQLITE_LIBS) $(LDLIBS) -lcriterion -o $@
$(BUILD)/bench/sec_flood: EXTRA_LIBS = $(DDS_LIBS)
$(BUILD)/bench/%: $(BUILD)/obj/bench/%.o $(PROG_LIBS)
	@mkdir -p $(@D)
	$(CC) $(LDFLAGS) $^ $(PKG_LIBS) $(EXTRA_LIBS) $(LDLIBS) -o $@

# --- the targets of the README ---
# `make demo`: a recording made by the project's own twin (havsim), replayed offline.
DEMO := $(BUILD)/demo/drill-demo.wav
$(DEMO): $(BUILD)/bin/havsim scenarios/demo.ini
	@mkdir -p $(@D)
	$(BUILD)/bin/havsim run --scenario scenarios/demo.ini --seed 7 --out $@
demo: deps
	@$(MAKE) --no-print-directory all $(DEMO)
	$(BUILD)/bin/havreplay --range 2000 --exposure-time 2.5h --track $(DEMO)

# `make run`: havd on its simulation in the foreground, one line per device per second, on
# the project's loopback-only DDS configuration unless CYCLONEDDS_URI is set; Ctrl-C stops.
run: deps
	@$(MAKE) --no-print-directory $(BUILD)/bin/havd $(BUILD)/bin/havctl $(BUILD)/bin/havtop
	@mkdir -p $(BUILD)/run/state $(BUILD)/run/rt
	CYCLONEDDS_URI=$${CYCLONEDDS_URI:-file://$(CURDIR)/dds/loopback.xml} \
	HAV_DDS_TAG=$${HAV_DDS_TAG:-run-$$(hostname)-$$$$} \
	$(BUILD)/bin/havd --sim --live --state-dir $(BUILD)/run/state --runtime-dir $(BUILD)/run/rt

check: deps
	@$(MAKE) --no-print-directory all
	@BUILD=$(BUILD) PYTHON=$(PYTHON) tests/run.sh

unit: all
	@BUILD=$(BUILD) PYTHON=$(PYTHON) tests/run.sh --unit

bench: deps
	@$(MAKE) --no-print-directory all
	@BUILD=$(BUILD) PYTHON=$(PYTHON) bench/run.sh

# `make cross-check`: dsp/ and the library compiled for arm64 (scripts/cross-check.sh).
cross-check: $(GEN_C)
	@BUILD=$(BUILD) scripts/cross-check.sh

# The fuzz harnesses carry ASan and UBSan themselves and ran in `make check`: their smoke
# test (tests/integ/fuzz_smoke.sh) skips here rather than run again for nothing.
asan:
	LSAN_OPTIONS=suppressions=$(CURDIR)/tests/support/lsan.supp:print_suppressions=0 \
	HAV_SKIP_FUZZ="make asan: the fuzz harnesses carry ASan+UBSan themselves and ran in make check" \
	$(MAKE) BUILD=build/asan OPTIMIZATION="-O1 -fno-omit-frame-pointer -fsanitize=address,undefined -fno-sanitize-recover=undefined" \
		LDFLAGS="-fsanitize=address,undefined" check

# --- fuzzing: every tests/fuzz/fuzz_<name>.c is a libFuzzer harness (docs/testing.md) ---
# Built with Debian's clang (libFuzzer's runtime: libclang-rt-14-dev) into $(FUZZ_BUILD), the
# code under test instrumented for coverage and checked by ASan and UBSan; seeds in
# tests/fuzz/corpus/<name>/. `make fuzz` runs each harness FUZZ_SECONDS; crashes are kept in
# $(FUZZ_BUILD)/crashes/<name>/ and named in the output (tests/fuzz/run.sh).
FUZZ_CC      ?= clang
FUZZ_BUILD   ?= build/fuzz
FUZZ_SECONDS ?= 60
FUZZ_SAN     := -fsanitize=address,undefined -fno-sanitize-recover=undefined
FUZZ_SRC     := $(wildcard tests/fuzz/fuzz_*.c)
FUZZ_BINS    := $(FUZZ_SRC:tests/fuzz/%.c=$(BUILD)/fuzzbin/%)

fuzz-build:
	@$(MAKE) --no-print-directory BUILD=$(FUZZ_BUILD) CC=$(FUZZ_CC) LDFLAGS= \
		OPTIMIZATION="-O1 -g -fno-omit-frame-pointer -fsanitize=fuzzer-no-link $(FUZZ_SAN)" \
		fuzz-bins
fuzz-bins: $(FUZZ_BINS)
$(BUILD)/fuzzbin/fuzz_%: $(BUILD)/obj/tests/fuzz/fuzz_%.o $(TEST_LIBS)
	@mkdir -p $(@D)
	$(CC) -fsanitize=fuzzer $(FUZZ_SAN) $^ $(PKG_LIBS) $(DDS_LIBS) $(SD_LIBS) $(SQLITE_LIBS) \
		$(LDLIBS) -o $@
fuzz: deps
	@$(MAKE) --no-print-directory fuzz-build
	@FUZZ_BUILD=$(FUZZ_BUILD) tests/fuzz/run.sh --seconds $(FUZZ_SECONDS)

# `make soak` (not in make check): havd for SOAK_SECONDS (3600) under crashing producers,
# hostile connections, command floods, kill -9 and a disk that fills (tests/soak/soak.sh).
SOAK_SECONDS ?= 3600
soak: deps
	@$(MAKE) --no-print-directory all
	@BUILD=$(BUILD) PYTHON=$(PYTHON) SOAK_SECONDS=$(SOAK_SECONDS) tests/soak/soak.sh

# --- install: programs, the contract (headers, library, pkg-config, IDL), data, systemd ---
PUBLIC_H := $(wildcard include/havtune/*.h)
# systemd units and the programs' example configs (systemd/NAME.conf -> NAME.conf.example)
UNITS    := $(wildcard systemd/*.service)
EXAMPLE_CONFS := $(filter-out systemd/havd-sysusers.conf,$(wildcard systemd/*.conf))
# havweb's pages (DATADIR/web; it serves a fixed list of them)
WEB_ASSETS := $(wildcard web/*.html web/*.css web/*.js web/*.svg)
install: $(PROGS) lib
	install -d $(DESTDIR)$(BINDIR) $(DESTDIR)$(DATADIR)/scenarios $(DESTDIR)$(LIBDIR)/pkgconfig \
		$(DESTDIR)$(INCLUDEDIR)/havtune $(DESTDIR)$(UNITDIR) $(DESTDIR)$(SYSUSERSDIR)
	install -m 0755 $(filter-out $(SCRIPT_PROGS),$(PROGS)) $(DESTDIR)$(BINDIR)/
	for p in $(SCRIPT_PROGS:$(BUILD)/bin/%=%); do \
		sed 's|@TEMPLATES@|$(DATADIR)/dds/secure|' scripts/$$p > $(DESTDIR)$(BINDIR)/$$p && \
		chmod 0755 $(DESTDIR)$(BINDIR)/$$p || exit 1; done
	install -d $(DESTDIR)$(DATADIR)/dds/secure
	install -m 0644 dds/loopback.xml dds/site.xml $(DESTDIR)$(DATADIR)/dds/
	install -m 0644 dds/secure/*.xml dds/secure/roles $(DESTDIR)$(DATADIR)/dds/secure/
	install -m 0644 systemd/havd-security.conf $(DESTDIR)$(DATADIR)/havd-security.conf.example
	install -m 0644 scenarios/*.ini $(DESTDIR)$(DATADIR)/scenarios/
	install -d $(DESTDIR)$(DATADIR)/web
	install -m 0644 $(WEB_ASSETS) $(DESTDIR)$(DATADIR)/web/
	install -m 0644 $(PUBLIC_H) $(GEN_H) $(DESTDIR)$(INCLUDEDIR)/havtune/
	install -m 0644 $(IDL_SRC) $(DESTDIR)$(DATADIR)/
	install -m 0644 $(LIBHAVTUNE_SO) $(LIBHAVTUNE_A) $(DESTDIR)$(LIBDIR)/
	ln -sf libhavtune.so.$(VERSION) $(DESTDIR)$(LIBDIR)/libhavtune.so.$(SOVERSION)
	ln -sf libhavtune.so.$(SOVERSION) $(DESTDIR)$(LIBDIR)/libhavtune.so
	install -m 0644 $(PCFILE) $(DESTDIR)$(LIBDIR)/pkgconfig/
	for u in $(UNITS); do sed -e 's|/usr/local/bin/|$(BINDIR)/|g' \
		-e 's|/usr/local/share/doc/|$(PREFIX)/share/doc/|g' $$u \
		> $(DESTDIR)$(UNITDIR)/$${u#systemd/} && chmod 0644 $(DESTDIR)$(UNITDIR)/$${u#systemd/} \
		|| exit 1; done
	install -m 0644 systemd/havd-sysusers.conf $(DESTDIR)$(SYSUSERSDIR)/havd.conf
	for c in $(EXAMPLE_CONFS); do install -m 0644 $$c $(DESTDIR)$(DATADIR)/$${c#systemd/}.example \
		|| exit 1; done
	for m in $(MAN_PAGES); do s=$${m##*.}; install -d $(DESTDIR)$(MANDIR)/man$$s && \
		install -m 0644 $$m $(DESTDIR)$(MANDIR)/man$$s/ || exit 1; done

uninstall:
	rm -f $(PROGS:$(BUILD)/bin/%=$(DESTDIR)$(BINDIR)/%)
	rm -rf $(DESTDIR)$(DATADIR) $(DESTDIR)$(INCLUDEDIR)/havtune
	rm -f $(DESTDIR)$(LIBDIR)/libhavtune.so* $(DESTDIR)$(LIBDIR)/libhavtune.a \
		$(DESTDIR)$(LIBDIR)/pkgconfig/havtune.pc
	rm -f $(UNITS:systemd/%=$(DESTDIR)$(UNITDIR)/%) $(DESTDIR)$(SYSUSERSDIR)/havd.conf
	for m in $(MAN_PAGES); do rm -f $(DESTDIR)$(MANDIR)/man$${m##*.}/$${m#man/}; done

# `make deb`: the Debian packages (debian/) built from a copy of this tree in $(DEB_OUT)/src,
# so the tree gets no build droppings; the .debs, .buildinfo and .changes land in $(DEB_OUT).
DEB_OUT  ?= $(BUILD)/deb
DEB_JOBS ?= -jauto
deb: deps
	@v=$$(dpkg-parsechangelog -S Version); [ "$$v" = "$(VERSION)" ] || \
		{ echo "deb: debian/changelog is at $$v, the Makefile's VERSION is $(VERSION)" >&2; exit 1; }
	rm -rf $(DEB_OUT) && mkdir -p $(DEB_OUT)/src
	tar -cf - --exclude=./.git --exclude=./build --exclude=./$(BUILD) . | tar -xf - -C $(DEB_OUT)/src
	cd $(DEB_OUT)/src && dpkg-buildpackage -us -uc -b $(DEB_JOBS)
	rm -rf $(DEB_OUT)/src
	lintian --fail-on error $(DEB_OUT)/*.changes
	@ls -1 $(DEB_OUT)/*.deb

clean:
	rm -rf $(BUILD)

help:
	@echo 'make [all]         programs, tests, benches and libhavtune into $$(BUILD) (build/)'
	@echo 'make run           havd on its simulation in the foreground (loopback DDS)'
	@echo 'make demo          a twin recording replayed by havreplay'
	@echo 'make check         every unit and integration test (with a short fuzz run)'
	@echo 'make unit          the unit tests only'
	@echo 'make asan          make check under ASan+UBSan+LSan in build/asan'
	@echo 'make fuzz          every libFuzzer harness of tests/fuzz for FUZZ_SECONDS (60) each,'
	@echo '                   built with FUZZ_CC (clang) into FUZZ_BUILD (build/fuzz); exit 1 on'
	@echo '                   any finding, kept in build/fuzz/crashes (docs/fuzzing.md)'
	@echo 'make fuzz-build    only build the harnesses'
	@echo 'make soak          havd under crashes, kill -9, floods and a full disk for'
	@echo '                   SOAK_SECONDS (3600); not in make check (tests/soak/soak.sh)'
	@echo 'make bench         the benchmarks (bench/run.sh)'
	@echo 'make cross-check   dsp/ and libhavtune compiled for arm64'
	@echo 'make install       into DESTDIR PREFIX (/usr/local); make uninstall'
	@echo 'make deb           the Debian packages into DEB_OUT ($$(BUILD)/deb)'
	@echo 'make deps          install the Debian packages the build and tests need'
	@echo 'make clean         remove $$(BUILD)'
	@echo 'CI=true adds -Werror; OPTIMIZATION, CFLAGS, CC, BUILD are honoured.'

-include $(shell find $(BUILD)/obj -name '*.d' 2>/dev/null)
