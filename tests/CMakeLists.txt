# Service-level tests: added per service (see docs/adding-a-service.md).
