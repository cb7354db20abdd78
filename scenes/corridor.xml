<scene version="3.0.0">
    <integrator type="path"><integer name="max_depth" value="1"/></integrator>
    <sensor type="fisheye">
        <string name="lens" value='{"model": "equidistant", "image_size": [1024, 1024], "principal_point": [511.5, 511.5], "fov_deg": 185.0, "params": {"f": 304.45428698670514}}'/>
        <transform name="to_world"><matrix value="-0.98891094076970476 0.051826626314443326 -0.13917310096006544 0.29999999999999999 -0.040023690524345637 -0.99546426915972919 -0.086307549050460577 -0.20000000000000001 -0.14301487832665843 -0.079780258404879234 0.98649979976990465 0 0 0 0 1"/></transform>
        <sampler type="stratified"><integer name="sample_count" value="64"/></sampler>
        <film type="hdrfilm"><integer name="width" value="1024"/><integer name="height" value="1024"/><string name="pixel_format" value="rgb"/><rfilter type="tent"/></film>
    </sensor>
    <shape type="rectangle" id="wall_000_+x">
        <transform name="to_world"><matrix value="0 0 -1 1.5 0 1.25 0 0 20 0 0 18 0 0 0 1"/></transform>
        <emitter type="area">
            <texture type="linepattern" name="radiance"><string name="spec" value='{"c": [1.5, 0.0, 18.0], "ea": [0.0, 0.0, 20.0], "eb": [0.0, 1.25, 0.0], "bg": 0.12, "layers": [{"kind": "glines", "axis": "s", "start": -0.875, "step": 0.07499999999999996, "count": 25, "value": 0.9, "angle": 0.0065691306888618186, "eye": [0.3, -0.2, 0.0]}, {"kind": "glines", "axis": "t", "start": -0.6666666666666667, "step": 0.4, "count": 4, "value": 0.9, "angle": 0.0065691306888618186, "eye": [0.3, -0.2, 0.0]}]}'/></texture>
        </emitter>
    </shape>
    <shape type="rectangle" id="wall_001_-x">
        <transform name="to_world"><matrix value="0 0 1 -1.5 1.25 0 0 0 0 20 0 18 0 0 0 1"/></transform>
        <emitter type="area">
            <texture type="linepattern" name="radiance"><string name="spec" value='{"c": [-1.5, 0.0, 18.0], "ea": [0.0, 1.25, 0.0], "eb": [0.0, 0.0, 20.0], "bg": 0.12, "layers": [{"kind": "glines", "axis": "s", "start": -0.6666666666666667, "step": 0.4, "count": 4, "value": 0.9, "angle": 0.0065691306888618186, "eye": [0.3, -0.2, 0.0]}, {"kind": "glines", "axis": "t", "start": -0.875, "step": 0.07499999999999996, "count": 25, "value": 0.9, "angle": 0.0065691306888618186, "eye": [0.3, -0.2, 0.0]}]}'/></texture>
        </emitter>
    </shape>
    <shape type="rectangle" id="wall_002_+y">
        <transform name="to_world"><matrix value="1.5 0 0 0 0 0 -1 1.25 0 20 0 18 0 0 0 1"/></transform>
        <emitter type="area">
            <texture type="linepattern" name="radiance"><string name="spec" value='{"c": [0.0, 1.25, 18.0], "ea": [1.5, 0.0, 0.0], "eb": [0.0, 0.0, 20.0], "bg": 0.12, "layers": [{"kind": "glines", "axis": "s", "start": -0.5555555555555556, "step": 0.33333333333333337, "count": 5, "value": 0.9, "angle": 0.0065691306888618186, "eye": [0.3, -0.2, 0.0]}, {"kind": "glines", "axis": "t", "start": -0.875, "step": 0.07499999999999996, "count": 25, "value": 0.9, "angle": 0.0065691306888618186, "eye": [0.3, -0.2, 0.0]}]}'/></texture>
        </emitter>
    </shape>
    <shape type="rectangle" id="wall_003_-y">
        <transform name="to_world"><matrix value="0 1.5 0 0 0 0 1 -1.25 20 0 0 18 0 0 0 1"/></transform>
        <emitter type="area">
            <texture type="linepattern" name="radiance"><string name="spec" value='{"c": [0.0, -1.25, 18.0], "ea": [0.0, 0.0, 20.0], "eb": [1.5, 0.0, 0.0], "bg": 0.12, "layers": [{"kind": "glines", "axis": "s", "start": -0.875, "step": 0.07499999999999996, "count": 25, "value": 0.9, "angle": 0.0065691306888618186, "eye": [0.3, -0.2, 0.0]}, {"kind": "glines", "axis": "t", "start": -0.5555555555555556, "step": 0.33333333333333337, "count": 5, "value": 0.9, "angle": 0.0065691306888618186, "eye": [0.3, -0.2, 0.0]}]}'/></texture>
        </emitter>
    </shape>
    <shape type="rectangle" id="wall_004_+z">
        <transform name="to_world"><matrix value="0 1.5 0 0 1.25 0 0 0 0 0 -1 38 0 0 0 1"/></transform>
        <emitter type="area">
            <texture type="linepattern" name="radiance"><string name="spec" value='{"c": [0.0, 0.0, 38.0], "ea": [0.0, 1.25, 0.0], "eb": [1.5, 0.0, 0.0], "bg": 0.12, "layers": [{"kind": "glines", "axis": "s", "start": -0.6666666666666667, "step": 0.4, "count": 4, "value": 0.9, "angle": 0.0065691306888618186, "eye": [0.3, -0.2, 0.0]}, {"kind": "glines", "axis": "t", "start": -0.5555555555555556, "step": 0.33333333333333337, "count": 5, "value": 0.9, "angle": 0.0065691306888618186, "eye": [0.3, -0.2, 0.0]}]}'/></texture>
        </emitter>
    </shape>
    <shape type="rectangle" id="wall_005_-z">
        <transform name="to_world"><matrix value="1.5 0 0 0 0 1.25 0 0 0 0 1 -2 0 0 0 1"/></transform>
        <emitter type="area">
            <texture type="linepattern" name="radiance"><string name="spec" value='{"c": [0.0, 0.0, -2.0], "ea": [1.5, 0.0, 0.0], "eb": [0.0, 1.25, 0.0], "bg": 0.12, "layers": [{"kind": "glines", "axis": "s", "start": -0.5555555555555556, "step": 0.33333333333333337, "count": 5, "value": 0.9, "angle": 0.0065691306888618186, "eye": [0.3, -0.2, 0.0]}, {"kind": "glines", "axis": "t", "start": -0.6666666666666667, "step": 0.4, "count": 4, "value": 0.9, "angle": 0.0065691306888618186, "eye": [0.3, -0.2, 0.0]}]}'/></texture>
        </emitter>
    </shape>
</scene>
