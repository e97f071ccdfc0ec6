"""`/centre-ca.crt`: the centre's certificate authority (`taiso serve --tls-centre-ca`) for phones,
tablets and display PCs to install once, so that the server's https pages open without a warning.

Public on purpose: a CA certificate is not a secret (its key never leaves the server's folder).
DER with the type iOS and Android open as "install a certificate"; `/centre-ca.pem` for PCs and the
Godot display. 404 when the server runs without its own CA.
"""

from __future__ import annotations

from cryptography import x509
from cryptography.hazmat.primitives import serialization
from fastapi import APIRouter, HTTPException, Request
from fastapi.responses import Response

router = APIRouter(tags=["centre certificate authority"])
DOWNLOAD = "taiso-centre-ca"


def _ca(request: Request) -> x509.Certificate:
    path = request.app.state.settings.centre_ca
    if path is None or not path.is_file():
        raise HTTPException(
            404, {"code": "no_centre_ca", "message": "This server does not use a certificate authority of its own."}
        )
    return x509.load_pem_x509_certificate(path.read_bytes())


@router.get("/centre-ca.crt", include_in_schema=False)
def ca_der(request: Request) -> Response:
    return Response(
        _ca(request).public_bytes(serialization.Encoding.DER),
        media_type="application/x-x509-ca-cert",
        headers={"Content-Disposition": f'attachment; filename="{DOWNLOAD}.crt"'},
    )


@router.get("/centre-ca.pem", include_in_schema=False)
def ca_pem(request: Request) -> Response:
    return Response(
        _ca(request).public_bytes(serialization.Encoding.PEM),
        media_type="application/x-pem-file",
        headers={"Content-Disposition": f'attachment; filename="{DOWNLOAD}.pem"'},
    )
