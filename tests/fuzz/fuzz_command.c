// SPDX-License-Identifier: MIT
// libFuzzer harness: a DDS command sample as havd receives it from any participant: Cyclone's
// check of the serialized payload (dds_stream_normalize_data, what a reader applies to every
// sample it receives), the read into havtune_Command, then havd's rule (daemon/command.c).
// Input: byte 0 = bit 0 the payload is big-endian (Cyclone swaps it), bit 1 XCDR2 (else XCDR1);
// then the CDR payload without its encapsulation header.
// HAV_FUZZ_WRITE_SEEDS=DIR: write the seed corpus (good and refused commands, each encoding)
// into DIR and exit.
#include <errno.h>
#include <math.h>
#include <string.h>

#include <dds/dds.h>
/* Cyclone's internal headers write GNU `asm`, not a keyword under -std=c11 */
#define asm __asm__
#include <dds/ddsi/ddsi_cdrstream.h>
#undef asm

#include <havtune/ids.h>

#include "command.h"
#include "config.h"
#include "fuzz.h"

#define FZ_MAX_PAYLOAD 4096

static void fz_write_seeds(const char *dir)
{
	static const struct { const char *name, *id, *mode; int kind; double pa; const char *op; } s[] = {
		{"reset_all", "*", "", havtune_CMD_RESET_EXPOSURE, 0, NULL},
		{"mode", "drill-7", "adaptive", havtune_CMD_SET_MODE, 0, NULL},
		{"pressure", "rig1.drill_A", "", havtune_CMD_SET_PRESSURE, 45e3, NULL},
		{"bad_id", "d\nforged", "", havtune_CMD_RESET_EXPOSURE, 0, NULL},
		{"bad_mode", "d", "turbo", havtune_CMD_SET_MODE, 0, NULL},
		{"bad_pressure", "d", "", havtune_CMD_SET_PRESSURE, 1e8, NULL},
		{"assign", "drill-7", "", havtune_CMD_ASSIGN, 0, "alice"},
		{"release", "drill-7", "", havtune_CMD_RELEASE, 0, NULL},
		{"bad_assign", "*", "", havtune_CMD_ASSIGN, 0, "unassigned"},
	};
	for (size_t i = 0; i < sizeof s / sizeof s[0]; i++)
		for (unsigned enc = 0; enc < 4; enc++) {
			havtune_Command c;
			dds_ostream_t os;
			char path[512];
			memset(&c, 0, sizeof c);
			snprintf(c.device_id, sizeof c.device_id, "%s", s[i].id);
			snprintf(c.mode, sizeof c.mode, "%s", s[i].mode);
			c.kind = (havtune_CommandKind)s[i].kind;
			c.pressure_pa = s[i].pa;
			snprintf(c.operator_id, sizeof c.operator_id, "%s", s[i].op ? s[i].op : "");
			c.seq = i;
			dds_ostream_init(&os, 0, enc & 2 ? 2 : 1);
			dds_stream_write_with_byte_order(&os, (const char *)&c,
							 havtune_Command_desc.m_ops,
							 enc & 1 ? DDSRT_BOSEL_BE : DDSRT_BOSEL_LE);
			snprintf(path, sizeof path, "%s/%s_%s_%s", dir, s[i].name, enc & 2 ? "xcdr2"
				 : "xcdr1", enc & 1 ? "be" : "le");
			FILE *f = fopen(path, "wb");
			FZ_ASSERT(f, "%s: cannot write", path);
			fputc((int)enc, f);
			fwrite(os.m_buffer, 1, os.m_index, f);
			fclose(f);
			dds_ostream_fini(&os);
		}
	exit(0);
}

int LLVMFuzzerInitialize(int *argc, char ***argv)
{
	const char *dir = getenv("HAV_FUZZ_WRITE_SEEDS");

	(void)argc;
	(void)argv;
	if (dir && *dir)
		fz_write_seeds(dir);
	return 0;
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
	static _Alignas(8) char buf[FZ_MAX_PAYLOAD];
	const uint32_t *ops = havtune_Command_desc.m_ops;
	havtune_Command c;
	dds_istream_t is;
	char err[512];
	uint32_t off = 0;

	if (size < 1 || size - 1 > sizeof buf)
		return 0;
	int bswap = (data[0] & 1) == (DDSRT_ENDIAN == DDSRT_LITTLE_ENDIAN);
	uint32_t xv = data[0] & 2 ? 2 : 1;
	uint32_t n = (uint32_t)(size - 1);
	memcpy(buf, data + 1, n);
	if (!dds_stream_normalize_data(buf, &off, n, bswap, xv, ops))
		return 0; /* Cyclone drops it: havd never sees it */
	memset(&c, 0x5a, sizeof c);
	dds_istream_init(&is, n, buf, xv);
	dds_stream_read(&is, (char *)&c, ops);
	dds_istream_fini(&is);
	/* what Cyclone hands over: bounded strings terminated within their fields */
	FZ_ASSERT(memchr(c.device_id, 0, sizeof c.device_id), "device_id unterminated");
	FZ_ASSERT(memchr(c.mode, 0, sizeof c.mode), "mode unterminated");
	FZ_ASSERT(memchr(c.operator_id, 0, sizeof c.operator_id), "operator_id unterminated");
	err[0] = 0;
	int rc = hav_command_check(&c, err, sizeof err);
	if (rc) {
		FZ_ASSERT(rc == -EINVAL, "returned %d", rc);
		FZ_ASSERT(err[0] && fz_one_line(err, sizeof err), "reason not one line: %s", err);
		return 0;
	}
	/* an accepted command is what command.h says */
	FZ_ASSERT(!strcmp(c.device_id, "*") || hav_device_id_valid(c.device_id), "id \"%s\"",
		  c.device_id);
	FZ_ASSERT(c.kind == havtune_CMD_RESET_EXPOSURE || c.kind == havtune_CMD_SET_MODE ||
			  c.kind == havtune_CMD_SET_PRESSURE || c.kind == havtune_CMD_ASSIGN ||
			  c.kind == havtune_CMD_RELEASE || c.kind == havtune_CMD_ACK_ALERT,
		  "kind %d", (int)c.kind);
	/* who holds a tool is said of one tool, to a valid operator (issue 13) */
	if (c.kind == havtune_CMD_ASSIGN || c.kind == havtune_CMD_RELEASE)
		FZ_ASSERT(strcmp(c.device_id, "*") != 0, "an assignment of *");
	if (c.kind == havtune_CMD_ASSIGN)
		FZ_ASSERT(hav_operator_id_valid(c.operator_id), "operator \"%s\"", c.operator_id);
	if (c.kind == havtune_CMD_SET_MODE)
		FZ_ASSERT(hav_config_mode_parse(c.mode) >= 0, "mode \"%s\"", c.mode);
	if (c.kind == havtune_CMD_SET_PRESSURE)
		FZ_ASSERT(isfinite(c.pressure_pa) && c.pressure_pa >= 0 &&
				  c.pressure_pa <= HAV_COMMAND_PRESSURE_MAX, "pressure %g",
			  c.pressure_pa);
	return 0;
}
