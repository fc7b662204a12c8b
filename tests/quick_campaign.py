"""The small real campaign the report tests share: 6 scenarios of 20 s (STL-RECOVER looks 10 s
ahead) of cbf-clf-qp, which violates the CLF decay, headway and comfort requirements."""

from __future__ import annotations

from pathlib import Path

from lbsc_fmi.report import write_campaign_report
from lbsc_fmi.verification.campaign import CampaignOptions, run_campaign
from lbsc_fmi.verification.results.outcomes import CampaignReport

QUICK = Path(__file__).parent / "data" / "quick_campaign.toml"


def quick_campaign(out: Path) -> tuple[CampaignReport, str]:
    """Run the campaign into ``out`` and write its report: the report and its HTML."""
    options = CampaignOptions(
        controller="cbf-clf-qp", out=out, campaign=QUICK, examples=6, duration=20.0,
        compare=False, progress=False, workers=1,
    )  # fmt: skip
    report = run_campaign(options)
    return report, Path(write_campaign_report(report, out)["html"]).read_text()
