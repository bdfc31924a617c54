<?xml version="1.0"?>
<!DOCTYPE robot [
  <!ENTITY % remote SYSTEM "http://example.invalid/evil.dtd">
  %remote;
]>
<robot name="pe">
  <link name="base_link"/>
</robot>
