#pragma once
// DDS Security for the distributed stack (README "Security"): whose keys a process uses, where
// they are in a PKI folder made by deploy/security/make-pki.sh, and the checks of a process's
// own credentials before Fast DDS sees them (so that each way they can be wrong gets one line).
//
// Identity and authority: every participant authenticates with a certificate of the run's
// identity CA (PKI-DH); its permissions, signed by the permissions CA, let drone K publish
// state, region and trajectory only in partition "droneK" and only the referee publish the
// mission status, in partition "referee" (Access-Permissions); topics, discovery and
// liveliness are encrypted (AES-GCM-GMAC) per the signed governance. A receiver takes a sample
// claiming drone K only from a writer in partition "droneK" (dds.h), so the id a sample claims
// is bound to the certificate that may write it.

#include <string>

namespace sprr::agents {

// The member a process speaks for, and its writers' partition: MemberName (config/scenario.h).

/// A member's files in a PKI folder (make-pki.sh's layout).
struct SecurityFiles {
  std::string identity_ca;     ///< identity_ca.pem
  std::string permissions_ca;  ///< permissions_ca.pem
  std::string governance;      ///< governance.p7s (signed by the permissions CA)
  std::string certificate;     ///< members/<member>/cert.pem
  std::string private_key;     ///< members/<member>/key.pem
  std::string permissions;     ///< members/<member>/permissions.p7s
};

/// The files of `member` (a MemberName) in pki_dir, as absolute paths (they become file:// URIs).
SecurityFiles SecurityFilesFor(const std::string& pki_dir, const std::string& member);

/// Checks a member's own credentials; throws InputError with one line naming the file when one
/// is missing, the certificate is not valid yet or any more, was not issued by the PKI's
/// identity CA, was issued to another member than `member`, or the key is not the
/// certificate's. The signatures of governance and permissions are Fast DDS's to check.
void CheckCredentials(const SecurityFiles& files, const std::string& member);

}  // namespace sprr::agents
