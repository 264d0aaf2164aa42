"""One APIRouter per resource: health, catalog (robots, surfaces), cot, terrains, plan (route, range)."""
