# SPDX-License-Identifier: MIT
# dds/secure/roles -> the C table of common/roles.c (Makefile: build/gen/hav_roles.h). Each
# topic name becomes (1u << HAV_T_NAME): a name that is not a topic of
# include/havtune/topics.h stops the build. A malformed row stops it with FILE:LINE.
function topics(f, out, n, a, i) {
	if (f == "-")
		return "0u"
	n = split(f, a, ",")
	out = ""
	for (i = 1; i <= n; i++) {
		if (a[i] !~ /^[a-z0-9_]+$/)
			bad("topic \"" a[i] "\" is not [a-z0-9_]+")
		out = out (i > 1 ? " | " : "") "(1u << HAV_T_" toupper(a[i]) ")"
	}
	return out
}
function bad(why) {
	printf "%s:%d: %s\n", FILENAME, FNR, why > "/dev/stderr"
	err = 1
	exit 2
}
BEGIN {
	print "/* Generated from dds/secure/roles by scripts/roles-h.awk: do not edit. */"
	print "#define HAV_ROLES_TABLE \\"
}
/^[ \t]*(#|$)/ { next }
{
	if (NF != 3)
		bad("expected 3 fields (role publish subscribe), found " NF)
	if ($1 !~ /^[a-z0-9_]+$/)
		bad("role \"" $1 "\" is not [a-z0-9_]+")
	printf "\t{ \"%s\", %s, %s }, \\\n", $1, topics($2), topics($3)
}
END {
	if (!err)
		print "\t/* end */"
}
