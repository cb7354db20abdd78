<scene version="3.0.0">
    <integrator type="path"><integer name="max_depth" value="1"/></integrator>
    <sensor type="fisheye">
        <string name="lens" value='{"model": "equidistant", "image_size": [1024, 1024], "principal_point": [511.5, 511.5], "fov_deg": 185.0, "params": {"f": 304.45428698670514}}'/>
        <transform name="to_world"><matrix value="-0.97278920583171347 0.10224426555364698 -0.20791169081775934 0.40000000000000002 -0.074733997584548295 -0.98786788244255153 -0.13613183479077171 -0.29999999999999999 -0.21930798120984327 -0.11688950765515504 0.96862833552286642 -0.80000000000000004 0 0 0 1"/></transform>
        <sampler type="stratified"><integer name="sample_count" value="64"/></sampler>
        <film type="hdrfilm"><integer name="width" value="1024"/><integer name="height" value="1024"/><string name="pixel_format" value="rgb"/><rfilter type="tent"/></film>
    </sensor>
    <shape type="rectangle" id="wall_000_+x">
        <transform name="to_world"><matrix value="0 0 -1 4 0 3 0 0 5 0 0 0 0 0 0 1"/></transform>
        <emitter type="area">
            <texture type="linepattern" name="radiance"><string name="spec" value='{"c": [4.0, 0.0, 0.0], "ea": [0.0, 0.0, 5.0], "eb": [0.0, 3.0, 0.0], "bg": 0.03, "layers": [{"kind": "glines", "axis": "s", "start": 0.16435402478574512, "step": 1.0, "count": 1, "angle": 0.013138261377723637, "eye": [0.4, -0.3, -0.8], "value": 1.0}, {"kind": "sine", "offset": 0.25975877827297256, "amp": 0.21261481906695406, "freq": 6.819127113996581, "phase": 2.4436653767928673, "width": 0.013138261377723637, "value": 0.5540386020089645, "s_min": -0.4228093278447346, "s_max": 0.6202834579805807}]}'/></texture>
        </emitter>
    </shape>
    <shape type="rectangle" id="wall_001_-x">
        <transform name="to_world"><matrix value="0 0 1 -4 3 0 0 0 0 5 0 0 0 0 0 1"/></transform>
        <emitter type="area">
            <texture type="linepattern" name="radiance"><string name="spec" value='{"c": [-4.0, 0.0, 0.0], "ea": [0.0, 3.0, 0.0], "eb": [0.0, 0.0, 5.0], "bg": 0.03, "layers": [{"kind": "glines", "axis": "t", "start": -0.27625594348335564, "step": 1.0, "count": 1, "angle": 0.013138261377723637, "eye": [0.4, -0.3, -0.8], "value": 1.0}, {"kind": "sine", "offset": -0.01983049763549527, "amp": 0.27237195858725005, "freq": 8.538304611693748, "phase": 2.24809352294186, "width": 0.013138261377723637, "value": 0.7286119322919044, "s_min": -0.7425044871392463, "s_max": 0.6754400241597575}, {"kind": "sine", "offset": -0.22692428429001343, "amp": 0.1479047501320403, "freq": 8.231920464033546, "phase": 1.427273254103204, "width": 0.013138261377723637, "value": 0.7492748578744169, "s_min": -0.9327877251340921, "s_max": 0.8661153181227184}]}'/></texture>
        </emitter>
    </shape>
    <shape type="rectangle" id="wall_002_+y">
        <transform name="to_world"><matrix value="4 0 0 0 0 0 -1 3 0 5 0 0 0 0 0 1"/></transform>
        <emitter type="area">
            <texture type="linepattern" name="radiance"><string name="spec" value='{"c": [0.0, 3.0, 0.0], "ea": [4.0, 0.0, 0.0], "eb": [0.0, 0.0, 5.0], "bg": 0.03, "layers": [{"kind": "glines", "axis": "s", "start": -0.5508317712765664, "step": 1.0, "count": 1, "angle": 0.013138261377723637, "eye": [0.4, -0.3, -0.8], "value": 1.0}, {"kind": "sine", "offset": -0.5260034129006105, "amp": 0.2176561036734076, "freq": 6.53032658101975, "phase": 3.8665786907160857, "width": 0.013138261377723637, "value": 0.6534710217047534, "s_min": -0.2022320513686311, "s_max": 0.9846682710209842}, {"kind": "sine", "offset": -0.36488277980986694, "amp": 0.26912105770267597, "freq": 2.4099762436363603, "phase": 2.1118857763128847, "width": 0.013138261377723637, "value": 0.5601117867579356, "s_min": -0.6397285066805705, "s_max": 0.8370594162298355}]}'/></texture>
        </emitter>
    </shape>
    <shape type="rectangle" id="wall_003_-y">
        <transform name="to_world"><matrix value="0 4 0 0 0 0 1 -3 5 0 0 0 0 0 0 1"/></transform>
        <emitter type="area">
            <texture type="linepattern" name="radiance"><string name="spec" value='{"c": [0.0, -3.0, 0.0], "ea": [0.0, 0.0, 5.0], "eb": [4.0, 0.0, 0.0], "bg": 0.03, "layers": [{"kind": "glines", "axis": "t", "start": -0.580166837365765, "step": 1.0, "count": 1, "angle": 0.013138261377723637, "eye": [0.4, -0.3, -0.8], "value": 1.0}, {"kind": "sine", "offset": 0.1492900860740518, "amp": 0.23237414024599962, "freq": 5.80537494025796, "phase": 5.8752333142921085, "width": 0.013138261377723637, "value": 0.8263414216486129, "s_min": -0.9978091998638815, "s_max": 0.8859234212700555}, {"kind": "sine", "offset": -0.37710090740875357, "amp": 0.0630053252661024, "freq": 4.831862878750697, "phase": 1.2472942445440403, "width": 0.013138261377723637, "value": 0.5363012182476488, "s_min": -0.5357340912105195, "s_max": 0.4389569062551381}, {"kind": "sine", "offset": 0.636426691167032, "amp": 0.17497395342191174, "freq": 4.976600373943529, "phase": 3.896916049018153, "width": 0.013138261377723637, "value": 0.8980386020941297, "s_min": -0.24084506004978767, "s_max": 0.568036111447277}, {"kind": "sine", "offset": -0.5390943134067328, "amp": 0.23225377926907737, "freq": 8.49196750037192, "phase": 6.0816596149688555, "width": 0.013138261377723637, "value": 0.5058825219861477, "s_min": -0.30908792780353933, "s_max": 0.9849560320530755}]}'/></texture>
        </emitter>
    </shape>
    <shape type="rectangle" id="wall_004_+z">
        <transform name="to_world"><matrix value="0 4 0 0 3 0 0 0 0 0 -1 5 0 0 0 1"/></transform>
        <emitter type="area">
            <texture type="linepattern" name="radiance"><string name="spec" value='{"c": [0.0, 0.0, 5.0], "ea": [0.0, 3.0, 0.0], "eb": [4.0, 0.0, 0.0], "bg": 0.03, "layers": [{"kind": "glines", "axis": "s", "start": 0.3759242870403269, "step": 1.0, "count": 1, "angle": 0.013138261377723637, "eye": [0.4, -0.3, -0.8], "value": 1.0}, {"kind": "sine", "offset": -0.6529801945723499, "amp": 0.232413861607486, "freq": 3.229589344217913, "phase": 5.423513122375916, "width": 0.013138261377723637, "value": 0.7165844880996367, "s_min": -0.7602304875700922, "s_max": 0.5381497769581267}, {"kind": "sine", "offset": -0.42067837844450134, "amp": 0.28552827762662447, "freq": 4.5557711777138, "phase": 0.662846390572469, "width": 0.013138261377723637, "value": 0.7516432606158837, "s_min": -0.258276357545706, "s_max": 0.5523017237726272}, {"kind": "sine", "offset": -0.003608226317333485, "amp": 0.18232804004919262, "freq": 7.500499904996652, "phase": 2.6053595402076226, "width": 0.013138261377723637, "value": 0.7937934287154917, "s_min": -0.43108569760820015, "s_max": 0.9456477492907027}, {"kind": "sine", "offset": -0.4917303828745029, "amp": 0.29315720345573876, "freq": 8.229548890043645, "phase": 5.1671271502276594, "width": 0.013138261377723637, "value": 0.6919951695231329, "s_min": -0.8141016642885569, "s_max": 0.8415044629746464}, {"kind": "sine", "offset": 0.5929422236968573, "amp": 0.11653256807307315, "freq": 5.772540853355308, "phase": 2.7818980697249724, "width": 0.013138261377723637, "value": 0.8724069263924621, "s_min": -0.9675914310492523, "s_max": 0.7856049565252488}]}'/></texture>
        </emitter>
    </shape>
    <shape type="rectangle" id="wall_005_-z">
        <transform name="to_world"><matrix value="4 0 0 0 0 3 0 0 0 0 1 -5 0 0 0 1"/></transform>
        <emitter type="area">
            <texture type="linepattern" name="radiance"><string name="spec" value='{"c": [0.0, 0.0, -5.0], "ea": [4.0, 0.0, 0.0], "eb": [0.0, 3.0, 0.0], "bg": 0.03, "layers": []}'/></texture>
        </emitter>
    </shape>
</scene>
