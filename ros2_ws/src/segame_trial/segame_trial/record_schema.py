"""One row of `segame calibrate-model`'s RECORDS.csv (calibrate_cli.py), apart from the parser: pydantic loads only
when a record file is read, not for `segame --help`."""

from __future__ import annotations

import math
from typing import Annotated

from pydantic import BaseModel, ConfigDict, Field


class RecordRow(BaseModel):
    """One frame of one camera in RECORDS.csv."""

    model_config = ConfigDict(extra="ignore")
    camera_id: str
    time_s: Annotated[float, Field(allow_inf_nan=False)]
    range_m: Annotated[float, Field(ge=0.0, allow_inf_nan=False)]
    off_axis_rad: Annotated[float, Field(ge=0.0, le=math.pi)]
    hit: Annotated[int, Field(ge=0, le=1)]
