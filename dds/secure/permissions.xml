<?xml version="1.0" encoding="UTF-8"?>
<!-- havtune DDS Security permissions of one identity: the template `havpki add` fills and signs
     with the site's permissions CA (DIR/NAME/permissions.p7s). One grant, for the identity's
     own certificate subject; what is not allowed is denied (<default>DENY</default>: a publish
     deny_rule would make Cyclone 0.10.2 refuse the topic itself, so the role could not even
     subscribe). @PUBLISH@ and @SUBSCRIBE@ become the role's <topic> lists, with the site's
     topic prefix. -->
<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"
     xsi:noNamespaceSchemaLocation="http://www.omg.org/spec/DDS-Security/20170801/omg_shared_ca_permissions.xsd">
  <permissions>
    <grant name="@NAME@">
      <subject_name>@SUBJECT@</subject_name>
      <validity>
        <not_before>@NOT_BEFORE@</not_before>
        <not_after>@NOT_AFTER@</not_after>
      </validity>
      <allow_rule>
        <domains><id_range><min>0</min><max>230</max></id_range></domains>
@PUBLISH@@SUBSCRIBE@
      </allow_rule>
      <default>DENY</default>
    </grant>
  </permissions>
</dds>
