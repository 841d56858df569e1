// SPDX-License-Identifier: MIT
// DDS Security of every havtune DDS program: the pre-flight check of the security files, the
// participant that carries its identity, and who sent a sample.
#ifndef HAV_DDSSEC_H
#define HAV_DDSSEC_H

#include <stddef.h>

#include <dds/dds.h>

/*
 * Cyclone DDS names its security files in the CYCLONEDDS_URI configuration
 * (Domain/Security/{Authentication,AccessControl}, file: URIs). When one is wrong Cyclone says
 * only that the participant could not be created; hav_dds_security_check reads the same files
 * first, with libcrypto, and says which file is wrong and how (docs/security.md). Every
 * program that creates a DDS participant calls it once, before the participant, and exits 2
 * when it fails (a bad configuration, like any other bad file).
 */

/**
 * Check the security files that $CYCLONEDDS_URI names, if it names any: the private key is
 * readable by its owner only and belongs to the certificate; the certificate and both CAs
 * are in their validity period; the certificate was issued by the identity CA; governance and
 * permissions are S/MIME documents signed by the permissions CA; the permissions hold a grant
 * for the certificate's subject that is in its validity period. On failure prints one line
 * "PROG: FILE: problem" on stderr.
 * @param prog  the program's name for the message (e.g. "havd"), not NULL
 * @return 0 when the configuration has no Security section, 1 when it has one and every check
 *         passed, -EINVAL when a check failed (the caller exits 2)
 */
int hav_dds_security_check(const char *prog);

/**
 * The subject of the identity checked last ("CN=havd,O=site"), or "" when not secured.
 */
const char *hav_dds_security_subject(void);

/**
 * dds_create_participant on a domain, with the checked identity's certificate subject in the
 * participant's USER_DATA (so that a receiver can name the sender; hav_dds_sender).
 * @param domain  0..232, or -1 for Cyclone's default domain
 * @return the participant, or a negative DDS return code
 */
dds_entity_t hav_dds_participant(long domain);

/**
 * Describe the sender of a sample read from rd, for a log line: the certificate subject it
 * claims, "authenticated" when this process runs secured and the sender's GUID was derived
 * from that subject (DDS Security's PKI-DH plugin makes the first 47 bits of a participant's
 * GUID from the SHA-256 of its certificate's subject), and the participant's GUID.
 * @param rd   the reader the sample came from
 * @param ph   the sample's dds_sample_info_t.publication_handle
 * @param buf  receives e.g. "CN=ops1,O=site (authenticated, participant 01a2...)" or
 *             "participant 01a2... (no identity)"; printable ASCII only
 * @param n    size of buf, > 0
 * @return 1 authenticated identity, 0 otherwise (buf still describes what is known)
 */
int hav_dds_sender(dds_entity_t rd, dds_instance_handle_t ph, char *buf, size_t n);

#endif
