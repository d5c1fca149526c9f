"""Time-domain simulation of linear networks: state-space models, exact discretisation,
block-by-block simulator."""
