"""The catalogue: ``GET /robots``, ``GET /robots/{robot_id}``, ``POST /robots`` (add a robot; its COT table is built
in the background, :mod:`hexcot.api.robots`) and ``GET /surfaces``."""

from __future__ import annotations

import re

from fastapi import APIRouter, Depends, Request, Response
from fastapi.responses import JSONResponse

from hexcot.costmodel.errors import ParameterError
from hexcot.costmodel.params import SURFACES

from ..access import Writer, rate_limit, take_rate
from ..deps import RobotsDep
from ..errors import ApiError, responses
from ..protocol import json_body
from ..schemas import ErrorResponse, RobotAccepted, RobotIn, RobotOut, RobotsOut, SurfacesOut

router = APIRouter(tags=["catalog"])


@router.get("/robots", response_model=RobotsOut, responses=responses(500), response_model_exclude_none=True)
def list_robots(robots: RobotsDep) -> dict:
    """Every robot (the presets, then the added ones by name): its parameters (SI units), key parameters, and
    its COT table's state (queued, building with progress, ready, failed or corrupt with the reason, missing)."""
    data = [robots.describe(robot) for robot in robots.robots()]
    return {"data": data, "count": len(data)}


@router.get(
    "/robots/{robot_id}",
    response_model=RobotOut,
    responses=responses(404, 409, 422, 500),
    response_model_exclude_none=True,
)
def get_robot(robot_id: str, robots: RobotsDep) -> dict:
    """One robot, as in ``GET /robots``: poll it to follow its table's build."""
    return robots.describe(robots.robot(robot_id))


def params_error(exc: ParameterError, part: str = "params") -> ApiError:
    """422 ``invalid_input`` for a rule between parameters, naming the field (``params.hip_spacing``,
    ``electrical.motor.resistance_ohm``)."""
    text = str(exc)
    named = re.match(r"'([A-Za-z_][\w.]*)'", text)
    if named is None:
        return ApiError(422, "invalid_input", f"'{part}': {text}", field=part)
    field = f"{part}.{named.group(1)}"
    return ApiError(422, "invalid_input", f"'{field}'{text[named.end() :]}", field=field)


@router.delete(
    "/robots/{robot_id}",
    status_code=204,
    responses=responses(401, 403, 404, 409, 422, 429, 500),
    dependencies=[Depends(rate_limit("builds"))],
)
def delete_robot(robot_id: str, robots: RobotsDep, who: Writer) -> Response:
    """Delete an added robot (the client that added it, or an admin), and its table unless another robot shares
    it; presets cannot be deleted (403)."""
    robots.delete(robot_id, who.owner_id, who.may("admin"))
    return Response(status_code=204)


@router.post(
    "/robots",
    status_code=202,
    response_model=RobotAccepted,
    responses={
        200: {"model": RobotOut, "description": "the robot is stored and its table is ready (nothing to build)"},
        202: {"model": RobotAccepted, "description": "stored; its table is queued or being built (status_url)"},
        **responses(401, 403, 409, 413, 415, 422, 500),
        429: {
            "model": ErrorResponse,
            "description": "`queue_full`: the build queue is full (nothing is stored); see Retry-After",
            "headers": {"Retry-After": {"description": "seconds to wait", "schema": {"type": "integer"}}},
        },
    },
    dependencies=[Depends(json_body)],
)
def add_robot(body: RobotIn, robots: RobotsDep, who: Writer, request: Request) -> JSONResponse:
    """Add a robot: its parameters are checked (each field's rule, then a few simulations on level ground: a robot
    that cannot walk is refused) and stored, and its COT table is queued for building in the background (202
    with the status URL). The same name with the same parameters again is answered with its state: 200 when the
    table is ready, else 202, queueing the build again if it is missing, failed or corrupt."""
    try:
        params = body.params.to_params()
    except ParameterError as exc:
        raise params_error(exc) from None
    try:
        electrical = None if body.electrical is None else body.electrical.to_model()
    except ParameterError as exc:
        raise params_error(exc, "electrical") from None
    # the build rate limit is taken only when a build is queued: adding a ready robot costs nothing
    robot, status = robots.submit(
        body.name,
        params,
        body.description,
        owner=who.owner_id,
        gate=lambda: take_rate(request, "builds"),
        electrical=electrical,
    )
    if status.state == "ready":
        return JSONResponse(robots.describe(robot), status_code=200)
    url = f"/robots/{robot.name}"
    accepted = {"id": robot.name, "state": status.state, "status_url": url}
    return JSONResponse(accepted, status_code=202, headers={"Location": url})


@router.get("/surfaces", response_model=SurfacesOut, responses=responses(500))
def list_surfaces() -> dict:
    """The surface presets: mu [-], k_s [N/m], a description and where the numbers come from."""
    data = [preset.to_dict() for preset in SURFACES.values()]
    return {"data": data, "count": len(data)}
