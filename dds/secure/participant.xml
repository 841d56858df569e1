<?xml version="1.0" encoding="UTF-8"?>
<!-- havtune: the Cyclone DDS configuration of one secured identity, written by `havpki add`.
     Use it as CYCLONEDDS_URI=file://@DIR@/dds.xml. Network: @NETWORK@.
     The security files are read from $CREDENTIALS_DIRECTORY when systemd passes them with
     LoadCredential= (systemd/havd-security.conf), else from @DIR@. HAV_DDS_TAG, when set,
     keeps parallel test runs apart (as in dds/loopback.xml). -->
<CycloneDDS xmlns="https://cdds.io/config">
  <Domain Id="any">
    <General>
      <Interfaces>
@INTERFACE@
      </Interfaces>
      <AllowMulticast>false</AllowMulticast>
      <MaxMessageSize>65500B</MaxMessageSize>
    </General>
    <Discovery>
      <ParticipantIndex>auto</ParticipantIndex>
      <MaxAutoParticipantIndex>64</MaxAutoParticipantIndex>
      <Peers>
@PEERS@
      </Peers>
      <Tag>${HAV_DDS_TAG}</Tag>
    </Discovery>
    <Security>
      <Authentication>
        <IdentityCA>file:${CREDENTIALS_DIRECTORY:-@DIR@}/identity_ca.pem</IdentityCA>
        <IdentityCertificate>file:${CREDENTIALS_DIRECTORY:-@DIR@}/cert.pem</IdentityCertificate>
        <PrivateKey>file:${CREDENTIALS_DIRECTORY:-@DIR@}/key.pem</PrivateKey>
      </Authentication>
      <AccessControl>
        <PermissionsCA>file:${CREDENTIALS_DIRECTORY:-@DIR@}/permissions_ca.pem</PermissionsCA>
        <Governance>file:${CREDENTIALS_DIRECTORY:-@DIR@}/governance.p7s</Governance>
        <Permissions>file:${CREDENTIALS_DIRECTORY:-@DIR@}/permissions.p7s</Permissions>
      </AccessControl>
      <Cryptographic/>
    </Security>
  </Domain>
</CycloneDDS>
