//! Studies: what the report shows beyond the contrast tables, computed from stages and
//! returned as serde records that the harness stores like cases.
