<?xml version="1.0"?>
<robot name="xi" xmlns:xi="http://www.w3.org/2001/XInclude">
  <xi:include href="/etc/passwd" parse="text"/>
  <link name="base_link"/>
</robot>
