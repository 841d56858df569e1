// SPDX-License-Identifier: MIT
// Tests of daemon/command: the rule for a DDS command sample before havd acts on it.
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <string.h>

#include <criterion/criterion.h>

#include "support/check.h"
#include "command.h"

static havtune_Command cmd(const char *id, int kind, const char *mode, double pa)
{
	havtune_Command c;
	memset(&c, 0, sizeof c);
	snprintf(c.device_id, sizeof c.device_id, "%s", id);
	c.kind = (havtune_CommandKind)kind;
	snprintf(c.mode, sizeof c.mode, "%s", mode);
	c.pressure_pa = pa;
	return c;
}

Test(command, good_commands_pass)
{
	char err[256];
	havtune_Command ok[] = {
		cmd("*", havtune_CMD_RESET_EXPOSURE, "", NAN),
		cmd("drill-7", havtune_CMD_RESET_EXPOSURE, "junk\r\n", NAN), /* mode unused */
		cmd("rig1.drill_A", havtune_CMD_SET_MODE, "adaptive", NAN),
		cmd("d", havtune_CMD_SET_MODE, "off", 0),
		cmd("d", havtune_CMD_SET_PRESSURE, "", 0),
		cmd("d", havtune_CMD_SET_PRESSURE, "", 1e7),
		cmd("012345678901234567890123456789012345678901234567890123456789012",
		    havtune_CMD_SET_PRESSURE, "", 45e3),
	};
	for (size_t i = 0; i < sizeof ok / sizeof ok[0]; i++)
		cr_assert_eq(hav_command_check(&ok[i], err, sizeof err), 0, "case %zu: %s", i, err);
	/* issue 13: assign, release, ack */
	havtune_Command a = cmd("drill-7", havtune_CMD_ASSIGN, "", 0);
	snprintf(a.operator_id, sizeof a.operator_id, "alice");
	cr_assert_eq(hav_command_check(&a, err, sizeof err), 0, "%s", err);
	a = cmd("drill-7", havtune_CMD_RELEASE, "", 0);
	cr_assert_eq(hav_command_check(&a, err, sizeof err), 0, "%s", err);
	a = cmd("*", havtune_CMD_ACK_ALERT, "", 0);
	snprintf(a.alert_id, sizeof a.alert_id, "eav/alice/2026-12-23");
	cr_assert_eq(hav_command_check(&a, err, sizeof err), 0, "%s", err);
}

/* An assignment to no one, the reserved id or a forged line is refused, quoted escaped. */
Test(command, bad_assignments_are_refused)
{
	static const struct { const char *op, *expect; } cases[] = {
		{"", "operator \"\": not"},
		{"unassigned", "operator \"unassigned\": not"},
		{"a b", "operator \"a b\""},
		{"x\nhavd: forged", "operator \"x\\nhavd: forged\""},
		{"012345678901234567890123456789012345678901234567", "not 1..47 chars"},
	};
	char err[256];
	for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
		havtune_Command c = cmd("drill-7", havtune_CMD_ASSIGN, "", 0);
		snprintf(c.operator_id, sizeof c.operator_id, "%s", cases[i].op);
		err[0] = 0;
		cr_assert_eq(hav_command_check(&c, err, sizeof err), -EINVAL, "case %zu", i);
		cr_assert(strstr(err, cases[i].expect), "case %zu: \"%s\" lacks \"%s\"", i, err,
			  cases[i].expect);
		cr_assert(!strpbrk(err, "\r\n"), "case %zu: not one line: %s", i, err);
	}
}

/* Issue 12, defect 3: ids that are empty, carry a space, a newline (a forged log line) or
 * format directives were acted on and logged as they are. */
Test(command, bad_commands_are_refused_with_one_line)
{
	static const struct { const char *id; int kind; const char *mode; double pa;
			      const char *expect; } cases[] = {
		{"", havtune_CMD_RESET_EXPOSURE, "", 0, "device_id \"\" is neither *"},
		{"drill 7", havtune_CMD_RESET_EXPOSURE, "", 0, "device_id \"drill 7\""},
		{"d\nhavd: forged", havtune_CMD_RESET_EXPOSURE, "", 0,
		 "device_id \"d\\nhavd: forged\""},
		{"%s%n", havtune_CMD_SET_MODE, "off", 0, "device_id \"%s%n\""},
		{"d ", havtune_CMD_SET_PRESSURE, "", 1, "device_id \"d \""},
		{"**", havtune_CMD_RESET_EXPOSURE, "", 0, "device_id \"**\""},
		{"d\xc3\xa9", havtune_CMD_RESET_EXPOSURE, "", 0, "device_id \"d\\xc3\\xa9\""},
		{"d", havtune_CMD_SET_MODE, "turbo", 0, "mode \"turbo\" is unknown"},
		{"d", havtune_CMD_SET_MODE, "off\r", 0, "mode \"off\\r\" is unknown"},
		{"d", havtune_CMD_SET_MODE, "", 0, "mode \"\" is unknown"},
		{"d", havtune_CMD_SET_PRESSURE, "", -1, "pressure -1 Pa out of range"},
		{"d", havtune_CMD_SET_PRESSURE, "", 1.0000001e7, "out of range 0..1e+07"},
		{"d", havtune_CMD_SET_PRESSURE, "", NAN, "pressure nan Pa"},
		{"d", havtune_CMD_SET_PRESSURE, "", INFINITY, "pressure inf Pa"},
		{"d", 6, "", 0, "kind 6 is unknown"},
		{"*", havtune_CMD_ASSIGN, "", 0, "an assignment names one device"},
		{"*", havtune_CMD_RELEASE, "", 0, "an assignment names one device"},
		{"d", -1, "", 0, "kind -1 is unknown"},
	};
	char err[256];
	for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
		havtune_Command c = cmd(cases[i].id, cases[i].kind, cases[i].mode, cases[i].pa);
		err[0] = 0;
		cr_assert_eq(hav_command_check(&c, err, sizeof err), -EINVAL, "case %zu", i);
		cr_assert(strstr(err, cases[i].expect), "case %zu: \"%s\" lacks \"%s\"", i, err,
			  cases[i].expect);
		cr_assert(!strpbrk(err, "\r\n"), "case %zu: not one line: %s", i, err);
	}
}

Test(command, unterminated_strings_are_refused)
{
	char err[256];
	havtune_Command c = cmd("d", havtune_CMD_RESET_EXPOSURE, "", 0);
	memset(c.device_id, 'a', sizeof c.device_id);
	cr_assert_eq(hav_command_check(&c, err, sizeof err), -EINVAL);
	cr_assert(strstr(err, "not terminated"), "%s", err);
	c = cmd("d", havtune_CMD_SET_MODE, "off", 0);
	memset(c.mode, 'o', sizeof c.mode);
	cr_assert_eq(hav_command_check(&c, err, sizeof err), -EINVAL);
	c = cmd("d", havtune_CMD_ASSIGN, "", 0);
	memset(c.operator_id, 'o', sizeof c.operator_id);
	cr_assert_eq(hav_command_check(&c, err, sizeof err), -EINVAL);
	c = cmd("d", havtune_CMD_RESET_EXPOSURE, "", 0);
	memset(c.sender, 's', sizeof c.sender);
	cr_assert_eq(hav_command_check(&c, err, sizeof err), -EINVAL);
	/* the longest terminated id passes */
	c = cmd("d", havtune_CMD_RESET_EXPOSURE, "", 0);
	memset(c.device_id, 'b', sizeof c.device_id - 1);
	c.device_id[sizeof c.device_id - 1] = 0;
	cr_assert_eq(hav_command_check(&c, err, sizeof err), 0, "63 characters: %s", err);
}
